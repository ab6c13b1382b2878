//! The dynamics seam: env snapshots ([`EnvDynamics`]) keep the rollout semantics of
//! `rollout_cost` (termination, truncation, refused steps) bit for bit and for any thread count,
//! and MPC on a vector-state model of Pendulum-v1's equations ([`VectorDynamics`]) plans exactly
//! as MPC on snapshots of the env.

use gprl_control::dynamics::{
    BatchStep, Dynamics, EnvDynamics, Reward, RewardFn, StateModel, VectorDynamics,
};
use gprl_control::mpc::{plan, rollout_cost, run_episode_with, PlanConfig, Planner, Rollouts};
use gprl_control::priors::PriorKind;
use gprl_control::{ControlError, Method, Result};
use gprl_envs::classic::pendulum::angle_normalize;
use gprl_envs::{Action, Env, Vector};

/// Pendulum-v1's equations (`crates/envs/src/classic/pendulum.rs`, Gymnasium's `pendulum.py`)
/// on the state `[θ, θ̇]`, written as a batched model, with the same float32 steps for the action.
struct PendulumModel {
    g: f64,
    /// Also predict the reward (the learned-reward path).
    with_reward: bool,
}

fn pendulum_cost(th: f64, thdot: f64, a: f64) -> f64 {
    let u = (a as f32).clamp(-2.0, 2.0);
    angle_normalize(th).powi(2) + 0.1 * thdot.powi(2) + (0.001f32 * (u * u)) as f64
}

impl StateModel for PendulumModel {
    fn state_dim(&self) -> usize {
        2
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn predict(&self, s: &[f64], a: &[f64], next: &mut [f64], rewards: &mut [f64]) -> Result<()> {
        for i in 0..a.len() {
            let (th, thdot) = (s[2 * i], s[2 * i + 1]);
            let u = (a[i] as f32).clamp(-2.0, 2.0);
            let (g, m, l, dt) = (self.g, 1.0f64, 1.0f64, 0.05);
            let newthdot = thdot
                + (3.0 * g / (2.0 * l) * th.sin() + (((3.0 / (m * l * l)) as f32) * u) as f64) * dt;
            let newthdot = newthdot.clamp(-8.0, 8.0);
            next[2 * i] = th + newthdot * dt;
            next[2 * i + 1] = newthdot;
            if self.with_reward {
                rewards[i] = -pendulum_cost(th, thdot, a[i]);
            }
        }
        Ok(())
    }
}

/// Pendulum-v1's reward as a known function of `(s, a, s')`.
struct PendulumReward;
impl RewardFn for PendulumReward {
    fn reward(&self, s: &[f64], a: &[f64], _next: &[f64]) -> f64 {
        -pendulum_cost(s[0], s[1], a[0])
    }
}

const LO: [f64; 1] = [-2.0];
const HI: [f64; 1] = [2.0];

fn pendulum_cfg(method: Method, prior: PriorKind) -> PlanConfig {
    let mut cfg = PlanConfig::new("Pendulum-v1", method, prior);
    cfg.samples = 32;
    cfg.warmstart_iters = 10;
    cfg
}

/// MPC on the state-vector model of the same equations: the planner's RNG draws the same
/// samples, every rollout cost is the same f64 (same operations in the same order, truncated
/// at the plant's remaining time limit like the TimeLimit snapshots), so the plan is identical.
fn plan_on_model(cfg: &PlanConfig, model: &PendulumModel, reward: Reward) -> Vec<Vec<f64>> {
    let mut env = gprl_envs::make("Pendulum-v1").unwrap();
    env.reset(Some(cfg.seed)).unwrap();
    let limit = env.max_episode_steps().unwrap();
    let r = run_episode_with(cfg, &mut *env, cfg.seed, |plant, t| {
        Ok(
            VectorDynamics::new(model, reward, &LO, &HI, plant.dt(), plant.state())?
                .with_steps_left(limit - t),
        )
    })
    .unwrap();
    assert_eq!(r.length, 200);
    r.actions
}

#[test]
fn mpc_on_a_pendulum_state_model_plans_exactly_as_on_env_snapshots() {
    for (m, p) in [
        (Method::Lbps, PriorKind::GpSe),
        (Method::Mppi, PriorKind::Independent),
    ] {
        let cfg = pendulum_cfg(m, p);
        let on_env = plan(&cfg).unwrap();
        let known = PendulumModel {
            g: 10.0,
            with_reward: false,
        };
        let learned = PendulumModel {
            g: 10.0,
            with_reward: true,
        };
        let a_known = plan_on_model(&cfg, &known, Reward::Known(&PendulumReward));
        let a_learned = plan_on_model(&cfg, &learned, Reward::Learned);
        assert_eq!(on_env.episodes[0].actions, a_known, "{m}: known reward");
        assert_eq!(on_env.episodes[0].actions, a_learned, "{m}: learned reward");
    }
}

#[test]
fn a_wrong_model_plans_differently() {
    // The seam really routes the rollouts through the model: a pendulum with g = 5 gives
    // another plan.
    let cfg = pendulum_cfg(Method::Mppi, PriorKind::Independent);
    let on_env = plan(&cfg).unwrap();
    let wrong = PendulumModel {
        g: 5.0,
        with_reward: false,
    };
    let a = plan_on_model(&cfg, &wrong, Reward::Known(&PendulumReward));
    assert_ne!(on_env.episodes[0].actions, a);
}

fn sequential_costs(env: &dyn Env, samples: &[f64], n: usize, d: usize) -> Vec<f64> {
    samples
        .chunks(n)
        .map(|x| rollout_cost(&mut *env.boxed_clone(), x, d))
        .collect()
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

#[test]
fn env_dynamics_keep_termination_truncation_and_refused_steps_bit_for_bit() {
    // MountainCarContinuous near the goal: full throttle terminates within a few steps, so
    // rows end at different times; the last row has a NaN action (the env refuses it).
    let mut env = gprl_envs::make("MountainCarContinuous-v0").unwrap();
    env.reset(Some(3)).unwrap();
    env.set_state(&[0.43, 0.02]).unwrap();
    let (k, h) = (7, 25);
    let mut samples: Vec<f64> = (0..k * h)
        .map(|i| ((i * 37 % 11) as f64 / 5.0 - 1.0) * if i / h < 3 { 1.0 } else { -0.3 })
        .collect();
    samples[(k - 1) * h] = f64::NAN;
    let want = sequential_costs(&*env, &samples, h, 1);
    // the goal bonus (+100) was collected: those rollouts terminated inside the horizon
    assert!(want[..3].iter().all(|c| *c < -90.0), "{want:?}");
    assert!(want[k - 1].is_nan());
    let model = EnvDynamics::new(&*env).unwrap();
    for threads in [1, 2, 3, 8] {
        let mut got = vec![0.0; k];
        Rollouts::new(threads)
            .evaluate(&model, &samples, &mut got)
            .unwrap();
        assert!(
            same_bits(&got, &want),
            "threads {threads}: {got:?} vs {want:?}"
        );
    }

    // Pendulum 10 steps before its time limit: a 30-step horizon is truncated after 10 steps.
    let mut env = gprl_envs::make("Pendulum-v1").unwrap();
    env.reset(Some(0)).unwrap();
    for _ in 0..190 {
        env.step(&Action::Continuous(Vector::from([0.5]))).unwrap();
    }
    let samples: Vec<f64> = (0..4 * 30).map(|i| (i % 5) as f64 * 0.4 - 0.8).collect();
    let want = sequential_costs(&*env, &samples, 30, 1);
    let model = EnvDynamics::new(&*env).unwrap();
    let mut got = vec![0.0; 4];
    model.rollout_costs(&samples, &mut got).unwrap();
    assert!(same_bits(&got, &want));
    let mut first10 = samples.clone();
    for row in first10.chunks_mut(30) {
        row[10..].fill(2.0);
    }
    let mut cut = vec![0.0; 4];
    model.rollout_costs(&first10, &mut cut).unwrap();
    assert!(
        same_bits(&cut, &got),
        "steps after truncation must not count"
    );
}

/// `x' = x + a` on a line; terminal once `x ≥ 1`, reward `x'` (known, the terminal step counts).
struct Line;
impl StateModel for Line {
    fn state_dim(&self) -> usize {
        1
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn predict(&self, s: &[f64], a: &[f64], next: &mut [f64], _r: &mut [f64]) -> Result<()> {
        for i in 0..a.len() {
            next[i] = s[i] + a[i];
        }
        Ok(())
    }
}
struct Position;
impl RewardFn for Position {
    fn reward(&self, _s: &[f64], _a: &[f64], next: &[f64]) -> f64 {
        next[0]
    }
    fn terminated(&self, next: &[f64]) -> bool {
        next[0] >= 1.0
    }
}

#[test]
fn vector_dynamics_stop_at_termination_and_at_the_steps_left() {
    let (lo, hi) = ([-1.0], [1.0]);
    let model =
        VectorDynamics::new(&Line, Reward::Known(&Position), &lo, &hi, 0.1, vec![0.0]).unwrap();
    // row 0: 0.5, 1.0 (terminal) — the rest ignored; row 1: never terminal
    let samples = [0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 0.1];
    let mut c = [0.0; 2];
    model.rollout_costs(&samples, &mut c).unwrap();
    assert_eq!(c[0], -(0.5 + 1.0));
    assert_eq!(
        c[1],
        -(0.1 + (0.1 + 0.1) + (0.1 + 0.1 + 0.1) + (0.1 + 0.1 + 0.1 + 0.1))
    );
    let model = model.with_steps_left(2);
    model.rollout_costs(&samples, &mut c).unwrap();
    assert_eq!(c, [-(0.5 + 1.0), -(0.1 + (0.1 + 0.1))]);
    // the batch state is one row per rollout
    let mut b = model.start(3).unwrap();
    let (mut r, mut done) = ([0.0; 3], [false, true, false]);
    model
        .step_batch(&mut b, &[1.0, 1.0, 0.25], &mut r, &mut done)
        .unwrap();
    assert_eq!(done, [true, true, false]);
    assert_eq!((r[0], r[2]), (1.0, 0.25));
    // shapes are checked
    assert!(matches!(
        model.rollout_costs(&samples[..7], &mut c),
        Err(ControlError::ShapeMismatch { .. })
    ));
    assert!(VectorDynamics::new(&Line, Reward::Learned, &lo, &hi, 0.1, vec![0.0, 1.0]).is_err());
}

/// A model that cannot predict.
struct Broken;
impl StateModel for Broken {
    fn state_dim(&self) -> usize {
        1
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn predict(&self, _s: &[f64], _a: &[f64], _n: &mut [f64], _r: &mut [f64]) -> Result<()> {
        Err(ControlError::InvalidConfig {
            field: "model",
            value: "broken".into(),
            reason: "cannot predict",
        })
    }
}

#[test]
fn planner_reports_model_errors_and_needs_a_bounded_box() {
    let cfg = pendulum_cfg(Method::Mppi, PriorKind::Independent);
    let (lo, hi) = ([-1.0], [1.0]);
    let broken = VectorDynamics::new(&Broken, Reward::Learned, &lo, &hi, 0.05, vec![0.0]).unwrap();
    let mut planner = Planner::new(&cfg, &broken, 0).unwrap();
    for threads in [1, 2] {
        let mut cfg = cfg.clone();
        cfg.threads = threads;
        let mut p = Planner::new(&cfg, &broken, 0).unwrap();
        assert!(matches!(
            p.step(&broken),
            Err(ControlError::InvalidConfig { field: "model", .. })
        ));
    }
    assert!(planner.warm_start(&broken).is_err());
    let inf = [f64::INFINITY];
    let unbounded =
        VectorDynamics::new(&Line, Reward::Learned, &lo, &inf, 0.05, vec![0.0]).unwrap();
    assert!(matches!(
        Planner::new(&cfg, &unbounded, 0),
        Err(ControlError::UnsupportedActionSpace { .. })
    ));
    // object safety: a planner takes any `&dyn Dynamics`
    let env = gprl_envs::make("Pendulum-v1").unwrap();
    let models: [&dyn Dynamics; 2] = [&EnvDynamics::new(&*env).unwrap(), &broken];
    assert_eq!(models.map(|m| m.action_dim()), [1, 1]);
    assert_eq!(models[0].name(), "Pendulum-v1");
}
