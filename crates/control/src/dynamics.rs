//! The dynamics seam of the planners: what receding-horizon control ([`crate::mpc`]) and episodic
//! policy search ([`crate::policy_search`]) roll candidate action sequences out on.
//!
//! Watson & Peters, "Inferring smooth control: Monte Carlo posterior policy iteration with
//! Gaussian processes" (CoRL 2022), plan on the true dynamics (the reference repository
//! JoeMWatson/monte-carlo-posterior-policy-iteration rolls out copies of the simulator); the same
//! planners run on a learned model (a GP or Bayesian-neural dynamics model, a posterior sample in
//! posterior sampling RL) once the model answers the same questions. Two traits split the seam:
//!
//! - [`Dynamics`] (object-safe, `&dyn Dynamics`): what a planner sees — the action box, the step
//!   length, and [`Dynamics::rollout_costs`], the costs (`−Σ rewards`) of a batch of action
//!   sequences from the model's current state.
//! - [`BatchStep`] (typed, with an associated batch-state type): one batched transition, driven
//!   over the horizon by [`rollout_batched`], which fixes the episode-end semantics for every
//!   model. An implementor of both writes `rollout_costs` as a call of [`rollout_batched`].
//!
//! Implementations:
//! - [`EnvDynamics`]: snapshots ([`Env::boxed_clone`]) of an environment — the true dynamics, the
//!   planners' behaviour before this seam existed, bit for bit. The batch state is one env clone
//!   per rollout (opaque to the planner).
//! - [`VectorDynamics`]: a [`StateModel`] on vector states `s ∈ R^{d_s}` (`s' = f(s, a)`, batched)
//!   with the reward either known ([`Reward::Known`], a [`RewardFn`] `r(s, a, s')`) or learned
//!   ([`Reward::Learned`], predicted by the model alongside `s'`).
//!
//! Layouts are row-major, as in the rest of the crate: a batch of action sequences is `[K, H·d_a]`
//! (row `k` holds `a_0, a_1, …, a_{H−1}` of rollout `k`), one step's actions are `[K, d_a]`, a
//! batch of vector states `[K, d_s]`; rewards, costs and done flags are `[K]`.
//!
//! Episode ends: a rollout stops at the first step that reports termination or truncation (the
//! reward of that step counts), so the horizon shrinks at the episode's end as the reference
//! code's `time_sequence` does; a row whose step fails gets a NaN cost, which the solver drops.
//!
//! A closed-form linear system `s' = A s + B a` with a quadratic reward, planned on by MPPI:
//!
//! ```
//! use gprl_control::dynamics::{Reward, RewardFn, StateModel, VectorDynamics};
//! use gprl_control::mpc::{PlanConfig, Planner};
//! use gprl_control::priors::PriorKind;
//! use gprl_control::{Method, Result};
//!
//! /// A discretised double integrator: position, velocity; the action is an acceleration.
//! struct DoubleIntegrator;
//! impl StateModel for DoubleIntegrator {
//!     fn state_dim(&self) -> usize { 2 }
//!     fn action_dim(&self) -> usize { 1 }
//!     fn predict(&self, s: &[f64], a: &[f64], next: &mut [f64], _r: &mut [f64]) -> Result<()> {
//!         for ((s, a), n) in s.chunks(2).zip(a).zip(next.chunks_mut(2)) {
//!             n[0] = s[0] + 0.1 * s[1];
//!             n[1] = s[1] + 0.1 * a;
//!         }
//!         Ok(())
//!     }
//! }
//! /// `−(x² + 0.1 v² + 0.01 a²)`.
//! struct Quadratic;
//! impl RewardFn for Quadratic {
//!     fn reward(&self, s: &[f64], a: &[f64], _next: &[f64]) -> f64 {
//!         -(s[0] * s[0] + 0.1 * s[1] * s[1] + 0.01 * a[0] * a[0])
//!     }
//! }
//!
//! let mut cfg = PlanConfig::new("double-integrator", Method::Mppi, PriorKind::Independent);
//! cfg.samples = 32;
//! cfg.horizon = 20;
//! cfg.warmstart_iters = 10;
//! let (lo, hi) = ([-1.0], [1.0]);
//! let model = VectorDynamics::new(&DoubleIntegrator, Reward::Known(&Quadratic), &lo, &hi, 0.1,
//!                                 vec![1.0, 0.0])?;
//! let mut planner = Planner::new(&cfg, &model, 0)?;
//! planner.warm_start(&model)?;
//! let (a, _) = planner.step(&model)?;
//! assert!(a[0] < 0.0, "pushes back towards the origin: {a:?}");
//! # Ok::<(), gprl_control::ControlError>(())
//! ```

use std::sync::{Mutex, PoisonError};

use gprl_envs::{Action, Env, Space, Vector};

use crate::error::{ControlError, Result};

/// A model the planners roll action sequences out on (object-safe: planners take
/// `&dyn Dynamics`). `Sync` because [`crate::mpc::Rollouts`] evaluates chunks of a batch on
/// several threads at once; for results independent of the thread count, a row's cost must not
/// depend on the other rows of its batch.
pub trait Dynamics: Sync {
    /// A name for messages (the env id for [`EnvDynamics`]).
    fn name(&self) -> &str;
    /// Action dimension `d_a`.
    fn action_dim(&self) -> usize {
        self.action_bounds().0.len()
    }
    /// The action box `(low, high)`, `d_a` entries each; planners need it finite.
    fn action_bounds(&self) -> (&[f64], &[f64]);
    /// Seconds per step (the time axis of GP action priors and of smoothness measures).
    fn dt(&self) -> f64;
    /// Costs of `K = costs.len()` action sequences `samples` (`[K, H·d_a]` row-major) from the
    /// model's current state: `costs[k] = −Σ_t r_t` over the steps until the first termination
    /// or truncation, NaN for a row whose rollout failed. Errors are failures of the whole batch
    /// (shapes, a model that cannot predict at all). Implementations built on [`BatchStep`] call
    /// [`rollout_batched`].
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> Result<()>;
}

/// One batched transition of a model, with a typed batch state: the per-step seam that
/// [`rollout_batched`] drives over the horizon.
pub trait BatchStep: Dynamics {
    /// State of a batch of rollouts (env clones, a `[K, d_s]` matrix, model scratch buffers).
    /// Built and used on one thread, so it need not be `Send`.
    type Batch;
    /// `k` rollouts, all at the model's current state.
    fn start(&self, k: usize) -> Result<Self::Batch>;
    /// Advance every row `i` with `!done[i]` by its action `actions[i·d_a..(i+1)·d_a]`
    /// (`actions` is `[K, d_a]`): write its reward to `rewards[i]`, and set `done[i]` when the
    /// step terminated or truncated the rollout. A row whose step fails gets a NaN reward and
    /// `done[i] = true`. Rows already done on entry must be left alone (their `rewards` entries
    /// are ignored, so a model may compute the whole batch and discard those rows).
    fn step_batch(
        &self,
        batch: &mut Self::Batch,
        actions: &[f64],
        rewards: &mut [f64],
        done: &mut [bool],
    ) -> Result<()>;
}

/// [`Dynamics::rollout_costs`] for any [`BatchStep`] model: start `K` rollouts, feed step `t` of
/// every sequence to [`BatchStep::step_batch`] for `t = 0, 1, …, H−1` (stopping early once every
/// row is done), and return `−Σ rewards` per row, each row summed in time order (so the costs are
/// those of `K` independent sequential rollouts, bit for bit).
pub fn rollout_batched<M: BatchStep + ?Sized>(
    model: &M,
    samples: &[f64],
    costs: &mut [f64],
) -> Result<()> {
    let k = costs.len();
    if k == 0 {
        return Ok(());
    }
    let d = model.action_dim().max(1);
    let n = samples.len() / k;
    if n * k != samples.len() || n % d != 0 {
        return Err(ControlError::ShapeMismatch {
            op: "rollout_costs (samples [K, H·d_a])",
            expected: k * d * (n / d).max(1),
            got: samples.len(),
        });
    }
    let horizon = n / d;
    let mut batch = model.start(k)?;
    let mut ret = vec![0.0; k];
    let mut done = vec![false; k];
    let mut live = vec![true; k];
    let mut rewards = vec![0.0; k];
    let mut actions = vec![0.0; k * d];
    for t in 0..horizon {
        for (i, a) in actions.chunks_mut(d).enumerate() {
            a.copy_from_slice(&samples[i * n + t * d..i * n + (t + 1) * d]);
        }
        model.step_batch(&mut batch, &actions, &mut rewards, &mut done)?;
        let mut any_live = false;
        for i in 0..k {
            if live[i] {
                ret[i] += rewards[i];
                live[i] = !done[i];
                any_live |= live[i];
            }
        }
        if !any_live {
            break;
        }
    }
    for (c, r) in costs.iter_mut().zip(&ret) {
        *c = -r;
    }
    Ok(())
}

/// The true dynamics: snapshots ([`Env::boxed_clone`]) of an environment, one clone per rollout,
/// as the CoRL 2022 reference code rolls out copies of the simulator. Rollouts stop at the env's
/// own termination and time-limit truncation; a step the env refuses (an action it rejects)
/// gives the row a NaN cost. Costs equal [`crate::mpc::rollout_cost`] on a fresh clone, bit for
/// bit (NaN for NaN).
pub struct EnvDynamics {
    // `Env` is `Send` but not `Sync`: the snapshot sits behind a mutex, held only while one
    // clone is taken per batch (the rollouts then clone that copy).
    snapshot: Mutex<Box<dyn Env>>,
    id: String,
    low: Vec<f64>,
    high: Vec<f64>,
    dt: f64,
}

impl EnvDynamics {
    /// A snapshot of `env` in its current state. Errors unless the action space is a `Box`
    /// (bounds may be infinite here; [`crate::mpc::Planner`] needs them finite).
    pub fn new(env: &dyn Env) -> Result<Self> {
        Self::from_boxed(env.boxed_clone())
    }

    /// Take `snapshot` itself as the model's state (no clone).
    pub fn from_boxed(snapshot: Box<dyn Env>) -> Result<Self> {
        let Space::Box { low, high } = snapshot.action_space() else {
            return Err(ControlError::UnsupportedActionSpace {
                env: snapshot.id().to_string(),
            });
        };
        Ok(Self {
            id: snapshot.id().to_string(),
            dt: snapshot.dt(),
            low,
            high,
            snapshot: Mutex::new(snapshot),
        })
    }

    fn base(&self) -> Box<dyn Env> {
        self.snapshot
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .boxed_clone()
    }
}

impl Dynamics for EnvDynamics {
    fn name(&self) -> &str {
        &self.id
    }
    fn action_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> Result<()> {
        rollout_batched(self, samples, costs)
    }
}

impl BatchStep for EnvDynamics {
    type Batch = Vec<Box<dyn Env>>;

    fn start(&self, k: usize) -> Result<Self::Batch> {
        let base = self.base();
        Ok((0..k).map(|_| base.boxed_clone()).collect())
    }

    fn step_batch(
        &self,
        envs: &mut Self::Batch,
        actions: &[f64],
        rewards: &mut [f64],
        done: &mut [bool],
    ) -> Result<()> {
        let d = self.low.len().max(1);
        for (i, env) in envs.iter_mut().enumerate() {
            if done[i] {
                continue;
            }
            let step = Vector::from_slice(&actions[i * d..(i + 1) * d])
                .and_then(|v| env.step(&Action::Continuous(v)));
            match step {
                Ok(s) => {
                    rewards[i] = s.reward;
                    done[i] = s.terminated || s.truncated;
                }
                Err(_) => {
                    rewards[i] = f64::NAN;
                    done[i] = true;
                }
            }
        }
        Ok(())
    }
}

/// A batched transition model on vector states: a learned dynamics model (GP, Bayesian neural
/// network, a posterior sample) or closed-form equations.
pub trait StateModel: Sync {
    /// State dimension `d_s`.
    fn state_dim(&self) -> usize;
    /// Action dimension `d_a`.
    fn action_dim(&self) -> usize;
    /// Next states `next` (`[K, d_s]`) of `states` (`[K, d_s]`) under `actions` (`[K, d_a]`).
    /// A model that learns the reward ([`Reward::Learned`]) also writes `rewards` (`[K]`); with
    /// [`Reward::Known`] the entries are overwritten afterwards and may be left alone.
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        rewards: &mut [f64],
    ) -> Result<()>;
    /// Whether `next` is terminal (default: never).
    fn terminated(&self, _next: &[f64]) -> bool {
        false
    }
}

/// A known reward `r(s, a, s')` (e.g. a task's cost function when only the dynamics are learned).
pub trait RewardFn: Sync {
    /// Reward of the transition `s → s'` under `a`.
    fn reward(&self, state: &[f64], action: &[f64], next: &[f64]) -> f64;
    /// Whether `next` is terminal (default: never).
    fn terminated(&self, _next: &[f64]) -> bool {
        false
    }
}

/// Where the rewards of a [`VectorDynamics`] rollout come from.
#[derive(Clone, Copy)]
pub enum Reward<'a> {
    /// A known reward function of `(s, a, s')`.
    Known(&'a dyn RewardFn),
    /// Predicted by the [`StateModel`] with the next state.
    Learned,
}

/// A [`StateModel`] from a current vector state, as a [`Dynamics`]: the learned-model
/// counterpart of [`EnvDynamics`]. A rollout ends when the model or the reward function reports
/// termination, or after `steps_left` steps ([`VectorDynamics::with_steps_left`]: the plant's
/// remaining time limit, so that the horizon shrinks at the episode's end as it does on env
/// snapshots). A row with a non-finite reward gets a NaN cost through the sum.
pub struct VectorDynamics<'a> {
    model: &'a dyn StateModel,
    reward: Reward<'a>,
    low: &'a [f64],
    high: &'a [f64],
    dt: f64,
    state: Vec<f64>,
    steps_left: Option<usize>,
}

/// The batch state of a [`VectorDynamics`] rollout.
pub struct VectorBatch {
    states: Vec<f64>,
    next: Vec<f64>,
    steps: usize,
}

impl<'a> VectorDynamics<'a> {
    /// `model` with `reward`, action box `low`/`high` (`d_a` entries each), step `dt` seconds,
    /// at `state` (`d_s` entries). Errors on mismatched dimensions or a non-positive `dt`.
    pub fn new(
        model: &'a dyn StateModel,
        reward: Reward<'a>,
        low: &'a [f64],
        high: &'a [f64],
        dt: f64,
        state: Vec<f64>,
    ) -> Result<Self> {
        let shape = |op, expected, got| {
            if expected == got {
                Ok(())
            } else {
                Err(ControlError::ShapeMismatch { op, expected, got })
            }
        };
        shape("VectorDynamics state", model.state_dim(), state.len())?;
        shape("VectorDynamics low", model.action_dim(), low.len())?;
        shape("VectorDynamics high", model.action_dim(), high.len())?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::InvalidConfig {
                field: "dt",
                value: dt.to_string(),
                reason: "must be positive",
            });
        }
        Ok(Self {
            model,
            reward,
            low,
            high,
            dt,
            state,
            steps_left: None,
        })
    }

    /// Truncate every rollout after `steps` steps (the plant's remaining time limit).
    pub fn with_steps_left(mut self, steps: usize) -> Self {
        self.steps_left = Some(steps);
        self
    }

    /// The current state.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// Move the model to `state` (e.g. the plant's state at the next control step).
    pub fn set_state(&mut self, state: &[f64]) -> Result<()> {
        if state.len() != self.state.len() {
            return Err(ControlError::ShapeMismatch {
                op: "VectorDynamics::set_state",
                expected: self.state.len(),
                got: state.len(),
            });
        }
        self.state.copy_from_slice(state);
        Ok(())
    }
}

impl Dynamics for VectorDynamics<'_> {
    fn name(&self) -> &str {
        "vector-state model"
    }
    fn action_dim(&self) -> usize {
        self.model.action_dim()
    }
    fn action_bounds(&self) -> (&[f64], &[f64]) {
        (self.low, self.high)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> Result<()> {
        rollout_batched(self, samples, costs)
    }
}

impl BatchStep for VectorDynamics<'_> {
    type Batch = VectorBatch;

    fn start(&self, k: usize) -> Result<VectorBatch> {
        Ok(VectorBatch {
            states: self.state.repeat(k),
            next: vec![0.0; k * self.state.len()],
            steps: 0,
        })
    }

    fn step_batch(
        &self,
        b: &mut VectorBatch,
        actions: &[f64],
        rewards: &mut [f64],
        done: &mut [bool],
    ) -> Result<()> {
        let (ds, da) = (self.state.len(), self.model.action_dim());
        self.model
            .predict(&b.states, actions, &mut b.next, rewards)?;
        b.steps += 1;
        let truncated = self.steps_left.is_some_and(|n| b.steps >= n);
        for i in 0..done.len() {
            if done[i] {
                continue;
            }
            let (s, a) = (
                &b.states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
            );
            let next = &b.next[i * ds..(i + 1) * ds];
            let mut term = self.model.terminated(next);
            if let Reward::Known(r) = self.reward {
                rewards[i] = r.reward(s, a, next);
                term |= r.terminated(next);
            }
            done[i] = term || truncated;
            // Rows done on entry keep their last state; the others move on.
            b.states[i * ds..(i + 1) * ds].copy_from_slice(next);
        }
        Ok(())
    }
}
