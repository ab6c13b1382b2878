//! The deep model-based loop on a double integrator with a Bayesian linear model: PSRL, Mean and
//! K-PSRL improve on random actions; K-PSRL with K = 1 is PSRL bit for bit; runs are
//! deterministic; PSAL runs; bad configurations are typed errors.

mod common;

use common::{DoubleIntegrator, LinearModel, QuadraticReward};
use gprl_control::mpc::PlanConfig;
use gprl_control::priors::PriorKind;
use gprl_control::Method;
use gprl_mbrl::run::Phase;
use gprl_mbrl::{run_mbrl, MbrlConfig, MbrlError, MbrlRun, PsalObjective, RunHooks, Strategy};
use gprl_models::Transitions;

fn planner() -> PlanConfig {
    let mut p = PlanConfig::new(
        "DoubleIntegrator-test",
        Method::Mppi,
        PriorKind::Independent,
    );
    p.samples = 32;
    p.horizon = 15;
    p.warmstart_iters = 5;
    p
}

fn config(strategy: Strategy) -> MbrlConfig {
    let mut cfg = MbrlConfig::new(3, 40, strategy, planner());
    cfg.seed = 11;
    cfg
}

fn run(strategy: Strategy, noise: f64) -> MbrlRun {
    let mut plant = DoubleIntegrator::new(noise);
    let mut model = LinearModel::new(2, 1, 1e-4, 1.0);
    let solved = |states: &[Vec<f64>]| states.last().is_some_and(|s| s[0].abs() < 0.2);
    let hooks = RunHooks {
        solved: Some(&solved),
        ..RunHooks::default()
    };
    run_mbrl(
        &mut plant,
        &mut model,
        &QuadraticReward,
        &config(strategy),
        hooks,
    )
    .unwrap()
}

#[test]
fn psrl_mean_and_k_psrl_stabilise_the_double_integrator() {
    for strategy in [Strategy::Psrl, Strategy::Mean, Strategy::KPsrl { k: 3 }] {
        let r = run(strategy.clone(), 0.0);
        assert_eq!(r.episodes.len(), 4);
        assert_eq!(r.episodes[0].phase, Phase::Random);
        let random = r.episodes[0].episode_return;
        let last = r.episodes.last().unwrap();
        assert_eq!(last.phase, Phase::Model);
        assert_eq!(last.length, 40);
        assert_eq!(last.states.len(), 41);
        assert_eq!(last.data_size, 120);
        assert!(last.fit.is_some() && last.effective_dim.unwrap() > 0.0);
        assert!(
            last.episode_return > random,
            "{}: {} vs random {random}",
            strategy.name(),
            last.episode_return
        );
        let x_end = last.states.last().unwrap()[0];
        assert!(x_end.abs() < 0.2, "{}: x_end {x_end}", strategy.name());
        assert!(
            r.episodes_to_solve.is_some_and(|e| e <= 3),
            "{:?}",
            r.episodes_to_solve
        );
    }
}

#[test]
fn k_psrl_with_one_sample_is_psrl_bit_for_bit_and_runs_are_deterministic() {
    let a = run(Strategy::Psrl, 0.01);
    let b = run(Strategy::KPsrl { k: 1 }, 0.01);
    for (x, y) in a.episodes.iter().zip(&b.episodes) {
        assert_eq!(x.episode_return.to_bits(), y.episode_return.to_bits());
        assert_eq!(x.states, y.states);
        assert_eq!(x.actions, y.actions);
    }
    let c = run(Strategy::Psrl, 0.01);
    for (x, y) in a.episodes.iter().zip(&c.episodes) {
        assert_eq!(x.episode_return.to_bits(), y.episode_return.to_bits());
        assert_eq!(x.states, y.states);
    }
    assert_eq!(a.episodes_to_solve, c.episodes_to_solve);
    // Another strategy (another planning model) acts differently.
    let d = run(Strategy::KPsrl { k: 2 }, 0.01);
    assert_ne!(a.episodes[1].actions, d.episodes[1].actions);
}

#[test]
fn psal_explores_and_the_held_out_error_is_recorded() {
    // Held-out transitions from a random episode of a differently seeded plant.
    let mut held = Transitions::new(2, 1);
    for i in 0..30 {
        let s = [0.1 * i as f64 - 1.0, 0.05 * i as f64 - 0.5];
        let a = [((i * 7) % 11) as f64 / 5.5 - 1.0];
        held.push(&s, &a, &[s[0] + 0.1 * s[1], s[1] + 0.1 * a[0]])
            .unwrap();
    }
    for objective in [PsalObjective::LogDet, PsalObjective::Trace] {
        let mut plant = DoubleIntegrator::new(0.01);
        let mut model = LinearModel::new(2, 1, 1e-4, 1.0);
        let mut seen = Vec::new();
        let mut observer = |rec: &gprl_mbrl::EpisodeRecord| {
            seen.push(rec.episode);
            std::ops::ControlFlow::Continue(())
        };
        let hooks = RunHooks {
            held_out: Some(&held),
            observer: Some(&mut observer),
            ..RunHooks::default()
        };
        let cfg = config(Strategy::Psal {
            objective,
            reward_weight: 0.0,
        });
        let r = run_mbrl(&mut plant, &mut model, &QuadraticReward, &cfg, hooks).unwrap();
        assert_eq!(seen, [0, 1, 2, 3]);
        assert_eq!(r.episodes_to_solve, None, "no predicate, nothing solved");
        let e = r.episodes[3].model_error.as_ref().unwrap();
        assert_eq!(e.points, 30);
        assert!(e.rmse < 0.05, "{e:?}");
        assert!((0.0..=1.0).contains(&e.coverage95));
        assert!(r.episodes[0].model_error.is_none());
        // Pure exploration moves: the planned episodes do not just sit still. (The trace
        // objective is not scale-free: its values, ~1e-4 here, are too flat for MPPI's fixed
        // temperature, so only the log-det objective is checked for movement.)
        let span = |k: usize| {
            let xs: Vec<f64> = r.episodes[k].states.iter().map(|s| s[1]).collect();
            xs.iter().cloned().fold(f64::MIN, f64::max)
                - xs.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert!(
            span(1) > 0.5 || objective == PsalObjective::Trace,
            "{objective:?}: velocity span {}",
            span(1)
        );
        let json = serde_json::to_string(&r).unwrap();
        let back: MbrlRun = serde_json::from_str(&json).unwrap();
        assert_eq!(back.episodes.len(), 4);
    }
}

#[test]
fn bad_configs_are_typed_errors() {
    let mut plant = DoubleIntegrator::new(0.0);
    let mut model = LinearModel::new(2, 1, 1e-4, 1.0);
    let mut go = |cfg: &MbrlConfig| {
        run_mbrl(
            &mut plant,
            &mut model,
            &QuadraticReward,
            cfg,
            RunHooks::default(),
        )
    };
    let mut cfg = config(Strategy::Psrl);
    cfg.episodes = 0;
    assert!(matches!(
        go(&cfg),
        Err(MbrlError::InvalidConfig {
            field: "episodes",
            ..
        })
    ));
    let cfg = config(Strategy::KPsrl { k: 0 });
    assert!(matches!(
        go(&cfg),
        Err(MbrlError::InvalidConfig {
            field: "strategy.k",
            ..
        })
    ));
    let mut cfg = config(Strategy::Mean);
    cfg.episode_steps = 0;
    assert!(go(&cfg).is_err());
    let mut cfg = config(Strategy::Mean);
    cfg.planner.horizon = 0;
    assert!(matches!(go(&cfg), Err(MbrlError::Control(_))));
    let mut wrong = LinearModel::new(3, 1, 1e-4, 1.0);
    let r = run_mbrl(
        &mut plant,
        &mut wrong,
        &QuadraticReward,
        &config(Strategy::Psrl),
        RunHooks::default(),
    );
    assert!(matches!(r, Err(MbrlError::ShapeMismatch { .. })));
    // The config round-trips through JSON, defaults filled in.
    let cfg = config(Strategy::Psal {
        objective: PsalObjective::LogDet,
        reward_weight: 0.5,
    });
    let json = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<MbrlConfig>(&json).unwrap(), cfg);
    let min: MbrlConfig = serde_json::from_str(
        r#"{"episodes": 2, "episode_steps": 10, "strategy": {"kind": "k_psrl", "k": 4},
            "planner": {"method": {"method": "mppi"}}}"#,
    )
    .unwrap();
    assert_eq!(min.random_episodes, 1);
    assert_eq!(min.refit_every, 1);
    assert_eq!(min.strategy, Strategy::KPsrl { k: 4 });
}

/// Gymnasium's Pendulum cost on `state() = (θ, θ̇)`: `−(norm(θ)² + 0.1 θ̇² + 0.001 u²)`.
struct PendulumReward;

impl gprl_control::dynamics::RewardFn for PendulumReward {
    fn reward(&self, s: &[f64], a: &[f64], _next: &[f64]) -> f64 {
        let th = (s[0] + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        -(th * th + 0.1 * s[1] * s[1] + 0.001 * a[0] * a[0])
    }
}

#[test]
fn the_loop_drives_a_registered_env_through_its_time_limit() {
    // Pendulum-v1 with its 200-step TimeLimit; a linear model is wrong for it, so only the
    // plumbing is checked: lengths, state layout, records, the time limit capping the episode.
    let mut plant = gprl_envs::make("Pendulum-v1").unwrap();
    let mut model = LinearModel::new(2, 1, 1e-2, 1.0);
    let mut p = planner();
    p.horizon = 10;
    let mut cfg = MbrlConfig::new(1, 250, Strategy::KPsrl { k: 2 }, p);
    cfg.seed = 3;
    let r = run_mbrl(
        &mut *plant,
        &mut model,
        &PendulumReward,
        &cfg,
        RunHooks::default(),
    )
    .unwrap();
    assert_eq!(r.episodes.len(), 2);
    for e in &r.episodes {
        assert_eq!(e.length, 200, "the TimeLimit ends the episode");
        assert_eq!(e.states.len(), 201);
        assert!(e.states.iter().all(|s| s.len() == 2));
        assert!(e.episode_return.is_finite() && e.episode_return < 0.0);
    }
    assert_eq!(r.episodes[1].data_size, 200);
    assert_eq!(r.model, "linear-blr");
}

#[test]
fn an_observer_break_ends_the_run_after_that_episode() {
    let mut plant = DoubleIntegrator::new(0.01);
    let mut model = LinearModel::new(2, 1, 1e-4, 1.0);
    let mut seen = Vec::new();
    let mut observer = |rec: &gprl_mbrl::EpisodeRecord| {
        seen.push(rec.episode);
        if rec.episode == 1 {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    };
    let hooks = RunHooks {
        observer: Some(&mut observer),
        ..RunHooks::default()
    };
    let r = run_mbrl(
        &mut plant,
        &mut model,
        &QuadraticReward,
        &config(Strategy::Mean),
        hooks,
    )
    .unwrap();
    assert_eq!(seen, [0, 1]);
    assert_eq!(r.episodes.len(), 2, "the breaking episode is kept");
    assert!(r.stopped_early);
    // A complete run does not say it stopped early, and its JSON has no such field.
    let full = run(Strategy::Mean, 0.01);
    assert!(!full.stopped_early);
    assert!(!serde_json::to_string(&full)
        .unwrap()
        .contains("stopped_early"));
}

#[test]
fn a_model_policy_on_the_mean_replays_the_loops_mean_episode() {
    use gprl_envs::{Action, Env, Vector};
    use gprl_mbrl::{ModelPolicy, PolicyModel};
    let mut plant = DoubleIntegrator::new(0.0);
    let mut model = LinearModel::new(2, 1, 1e-4, 1.0);
    let cfg = config(Strategy::Mean);
    let r = run_mbrl(
        &mut plant,
        &mut model,
        &QuadraticReward,
        &cfg,
        RunHooks::default(),
    )
    .unwrap();
    // The model after the loop is the one that planned the last episode (refit_every = 1).
    let last = r.episodes.last().unwrap();
    let mut policy = ModelPolicy::new(
        &model,
        PolicyModel::Mean,
        QuadraticReward,
        cfg.planner.clone(),
        vec![-1.0],
        vec![1.0],
        0.1,
        cfg.episode_steps,
        0,
    )
    .unwrap();
    policy.reset(last.seed);
    let mut env = DoubleIntegrator::new(0.0);
    env.reset(Some(last.seed)).unwrap();
    let mut actions = Vec::new();
    for _ in 0..last.length {
        let a = policy.act(&env.state).unwrap();
        env.step(&Action::Continuous(Vector::from_slice(&a).unwrap()))
            .unwrap();
        actions.push(a);
    }
    assert_eq!(actions, last.actions);
    assert_eq!(policy.steps(), last.length);
    // Bad states are typed errors, not panics.
    assert!(policy.act(&[0.0]).is_err());
    assert!(policy.act(&[f64::NAN, 0.0]).is_err());
}
