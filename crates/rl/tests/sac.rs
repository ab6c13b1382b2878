//! SAC's schedule of acting and training against SB3's `OffPolicyAlgorithm` semantics, gSDE's
//! noise-matrix clock, checkpoints, determinism, and a short seeded learning test on Pendulum-v1.

use gprl_envs::{Action, Env, Obs, Space};
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::config::TrainConfig;
use gprl_rl::runner::{evaluate, train, RunEnv};
use gprl_rl::sac::{EntCoef, Sac, SacConfig};

fn space(d: usize) -> Space {
    Space::Box {
        low: vec![-2.0; d],
        high: vec![1.0; d],
    }
}

fn small(total: u64, train_freq: u64, gradient_steps: i64, learning_starts: u64) -> SacConfig {
    SacConfig {
        net_arch: vec![8],
        batch_size: 4,
        buffer_size: 1000,
        total_timesteps: total,
        train_freq,
        gradient_steps,
        learning_starts,
        ..SacConfig::default()
    }
}

/// One explore step on a synthetic transition; returns the action and the update's metrics.
fn step(a: &mut Sac, k: u64) -> (Action, bool) {
    let x = (k % 7) as f64 / 7.0;
    let obs = Obs::from([x, -x, 0.5]);
    let action = a.act(&obs, Mode::Explore).unwrap();
    a.observe(&Transition {
        obs,
        action,
        reward: -x,
        next_obs: Obs::from([x + 0.1, -x, 0.5]),
        terminated: k % 11 == 10,
        truncated: false,
    })
    .unwrap();
    (action, a.update().unwrap().updated)
}

/// SB3 trains after each whole rollout of `train_freq` steps once `num_timesteps >
/// learning_starts`, `gradient_steps` (−1: `train_freq`) steps each, and stops learning with the
/// rollout that reaches `total_timesteps`.
#[test]
fn training_follows_rollouts_learning_starts_and_the_budget() {
    let mut a = Sac::new(small(10, 4, -1, 5), 3, &space(2), 0).unwrap();
    let mut trained_at = Vec::new();
    for k in 1..=30 {
        if step(&mut a, k).1 {
            trained_at.push(k);
        }
    }
    assert_eq!(trained_at, vec![8, 12]);
    assert_eq!(a.n_updates(), 8);
    assert_eq!(a.num_timesteps(), 12);
    assert_eq!(a.buffer_len(), 12);
    let mut a = Sac::new(small(20, 1, 2, 3), 3, &space(1), 0).unwrap();
    let trained: Vec<u64> = (1..=25).filter(|&k| step(&mut a, k).1).collect();
    assert_eq!(trained, (4..=20).collect::<Vec<_>>());
    assert_eq!(a.n_updates(), 34);
}

/// Warm-up actions are uniform over the box (not the initial policy's), the rest within it.
#[test]
fn warm_up_is_uniform_over_the_bounds() {
    let mut a = Sac::new(small(3000, 1, 1, 2000), 3, &space(1), 1).unwrap();
    let mut xs = Vec::new();
    for k in 0..2000 {
        let obs = Obs::from([0.0, 0.0, 0.0]);
        let Action::Continuous(v) = a.act(&obs, Mode::Explore).unwrap() else {
            panic!()
        };
        a.observe(&Transition {
            obs,
            action: Action::Continuous(v),
            reward: 0.0,
            next_obs: obs,
            terminated: false,
            truncated: k % 200 == 199,
        })
        .unwrap();
        xs.push(v[0]);
    }
    assert!(xs.iter().all(|x| (-2.0..=1.0).contains(x)));
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let below = xs.iter().filter(|x| **x < -0.5).count() as f64 / xs.len() as f64;
    assert!((mean + 0.5).abs() < 0.06, "mean {mean}");
    assert!((below - 0.5).abs() < 0.04, "below the midpoint {below}");
}

/// gSDE: a new noise matrix at the start of every rollout and every `sde_sample_freq` steps
/// within one; the behaviour between redraws is a deterministic function of the state.
#[test]
fn gsde_redraws_its_noise_matrix_on_its_clock() {
    for (freq, train_freq, want) in [
        (-1i64, 8u64, vec![1, 9, 17]),
        (3, 8, vec![1, 4, 7, 9, 12, 15, 17, 20, 23]),
    ] {
        let cfg = SacConfig {
            use_sde: true,
            sde_sample_freq: freq,
            use_sde_at_warmup: true,
            ..small(1000, train_freq, 1, 100)
        };
        let mut a = Sac::new(cfg, 3, &space(1), 2).unwrap();
        let mut last = a.exploration_matrix().to_vec();
        let mut redrawn = Vec::new();
        for k in 1..=24u64 {
            step(&mut a, k);
            if a.exploration_matrix() != last.as_slice() {
                redrawn.push(k);
                last = a.exploration_matrix().to_vec();
            }
        }
        assert_eq!(redrawn, want, "sde_sample_freq {freq}");
    }
    // Same state, same matrix: the same action.
    let cfg = SacConfig {
        use_sde: true,
        use_sde_at_warmup: true,
        ..small(1000, 50, 1, 100)
    };
    let mut a = Sac::new(cfg, 3, &space(2), 3).unwrap();
    let obs = Obs::from([0.3, -0.2, 0.1]);
    let first = a.act(&obs, Mode::Explore).unwrap();
    assert_eq!(a.act(&obs, Mode::Explore).unwrap(), first);
    assert_ne!(
        a.act(&Obs::from([0.9, 0.2, 0.1]), Mode::Explore).unwrap(),
        first
    );
}

/// Evaluation acts on the mode: repeatable, and the same after a save / load into an agent
/// built with another seed.
#[test]
fn evaluation_is_the_mode_and_survives_a_checkpoint() {
    for sde in [false, true] {
        let cfg = SacConfig {
            use_sde: sde,
            ent_coef: EntCoef::Auto { initial: 0.5 },
            ..small(200, 2, 2, 10)
        };
        let mut a = Sac::new(cfg.clone(), 3, &space(2), 4).unwrap();
        for k in 1..=60 {
            step(&mut a, k);
        }
        let obs = Obs::from([0.2, 0.4, -0.1]);
        let e = a.act(&obs, Mode::Evaluate).unwrap();
        assert_eq!(a.act(&obs, Mode::Evaluate).unwrap(), e);
        let mut b = Sac::new(cfg, 3, &space(2), 99).unwrap();
        assert_ne!(b.act(&obs, Mode::Evaluate).unwrap(), e);
        b.load(&a.save().unwrap()).unwrap();
        assert_eq!(b.act(&obs, Mode::Evaluate).unwrap(), e);
        assert_eq!(b.save().unwrap(), a.save().unwrap());
        assert!((b.ent_coef() - a.ent_coef()).abs() == 0.0 && a.ent_coef() != 0.5);
    }
    let a = Sac::new(small(10, 1, 1, 1), 3, &space(1), 0).unwrap();
    let mut other = Sac::new(small(10, 1, 1, 1), 3, &space(2), 0).unwrap();
    assert!(other.load(&a.save().unwrap()).is_err());
    assert!(other.load(&serde_json::json!({"agent": "dqn"})).is_err());
}

/// Bad input is a typed error: discrete or unbounded spaces, wrong observation sizes, NaN.
#[test]
fn bad_spaces_and_inputs_are_errors() {
    let cfg = small(10, 1, 1, 1);
    assert!(Sac::new(cfg.clone(), 3, &Space::Discrete { n: 2 }, 0).is_err());
    let unbounded = Space::Box {
        low: vec![f64::NEG_INFINITY],
        high: vec![1.0],
    };
    assert!(Sac::new(cfg.clone(), 3, &unbounded, 0).is_err());
    let mut a = Sac::new(cfg, 3, &space(1), 0).unwrap();
    assert!(a.act(&Obs::from([0.0, 0.0]), Mode::Explore).is_err());
    assert!(a
        .act(&Obs::from([0.0, f64::NAN, 0.0]), Mode::Explore)
        .is_err());
    let t = Transition {
        obs: Obs::from([0.0, 0.0, 0.0]),
        action: Action::Discrete(0),
        reward: 0.0,
        next_obs: Obs::from([0.0, 0.0, 0.0]),
        terminated: false,
        truncated: false,
    };
    assert!(a.observe(&t).is_err());
}

fn pendulum(seed: u64, steps: u64) -> (TrainConfig, SacConfig) {
    let mut t = TrainConfig::new("Pendulum-v1", seed, steps / 200);
    t.max_steps = Some(steps);
    let cfg = SacConfig {
        learning_rate: gprl_rl::sac::Schedule::Constant(1e-3),
        net_arch: vec![64, 64],
        batch_size: 128,
        total_timesteps: steps,
        ..SacConfig::default()
    };
    (t, cfg)
}

fn run(t: &TrainConfig, cfg: &SacConfig) -> (f64, serde_json::Value) {
    let out = train(
        t,
        |env: &mut dyn Env| -> gprl_rl::Result<Box<dyn Agent>> {
            let obs_dim = env.observation_space().dim();
            Ok(Box::new(Sac::new(
                cfg.clone(),
                obs_dim,
                &env.action_space(),
                t.seed,
            )?))
        },
        &mut [],
    )
    .unwrap();
    let mut agent = out.agent;
    let mut env = RunEnv::new(t).unwrap();
    let r = evaluate(agent.as_mut(), &mut env, 5, 12345).unwrap();
    (r.mean_return, agent.save().unwrap())
}

/// Same seed, same bytes: two runs of 600 steps save identical checkpoints.
#[test]
fn the_same_seed_gives_the_same_bytes() {
    let (t, cfg) = pendulum(3, 600);
    let (r1, s1) = run(&t, &cfg);
    let (r2, s2) = run(&t, &cfg);
    assert_eq!(s1.to_string(), s2.to_string());
    assert_eq!(r1.to_bits(), r2.to_bits());
    let (t, cfg) = pendulum(4, 600);
    assert_ne!(run(&t, &cfg).1.to_string(), s1.to_string());
}

/// A short seeded learning test: 4000 steps on Pendulum-v1 with [64, 64] networks swing the
/// pendulum up and hold it (random policy: about −1200; the zoo's 2e4-step SAC: −157; seeds 0-5
/// measured −123 … −125).
#[test]
fn sac_learns_to_swing_up_the_pendulum() {
    let (t, cfg) = pendulum(0, 4000);
    let (mean, _) = run(&t, &cfg);
    assert!(mean > -250.0, "mean evaluation return {mean}");
}
