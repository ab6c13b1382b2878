//! Receding-horizon model predictive control with Monte Carlo posterior policy iteration
//! (Watson & Peters, CoRL 2022; reference code `mpc/mpc.py` in
//! JoeMWatson/monte-carlo-posterior-policy-iteration). The planner rolls candidate action
//! sequences out on a model through the [`Dynamics`] seam: [`plan`], [`plan_with`] and
//! [`run_episode`] use the true dynamics, [`EnvDynamics`] snapshots ([`Env::boxed_clone`]) of
//! the real environment; [`run_episode_with`] and [`Planner`] take any model (a learned one
//! included, see [`crate::dynamics`]).
//!
//! Per episode: build the prior over the first `horizon` steps, run `warmstart_iters` iterations
//! at t = 0, then at every step shift the solution in time (the GP time shift for matrix-normal
//! priors, with `anneal`), run `iters_per_step` iterations, execute the first action of the mean
//! (iCEM: of the best sample), clipped to the action bounds. CEM and iCEM restart their
//! covariance each step, MPPI never refits it. The cost of a sequence is minus the sum of its
//! rewards, stopping at termination or truncation (so the horizon shrinks at the episode's end,
//! as the reference code's `time_sequence` does).

use std::time::Instant;

use gprl_envs::{Action, Env, Frame, Vector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dynamics::{Dynamics, EnvDynamics};
use crate::error::{ControlError, Result};
use crate::metrics;
use crate::priors::{MatrixNormal, Policy, PriorConfig, PriorKind, TimeKernel};
use crate::solver::{iterate, IterStats, Method, MethodConfig, Workspace};

/// Configuration of `gprl plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanConfig {
    /// Registered environment name (default `Pendulum-v1`).
    #[serde(default = "PlanConfig::d_env")]
    pub env: String,
    /// Method and hyperparameters.
    pub method: MethodConfig,
    /// Action prior.
    #[serde(default)]
    pub prior: PriorConfig,
    /// Samples per iteration K (default 64).
    #[serde(default = "PlanConfig::d_samples")]
    pub samples: usize,
    /// Planning horizon H in steps (default 30).
    #[serde(default = "PlanConfig::d_horizon")]
    pub horizon: usize,
    /// Episodes (seeds `seed, seed + 1, …`; default 1).
    #[serde(default = "PlanConfig::d_episodes")]
    pub episodes: usize,
    /// First seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Episode length cap (default: the env's registered time limit).
    #[serde(default)]
    pub max_steps: Option<usize>,
    /// Iterations at t = 0 before the first action (default 50).
    #[serde(default = "PlanConfig::d_warm")]
    pub warmstart_iters: usize,
    /// Iterations per control step (default 1; 2 for LBPS).
    #[serde(default)]
    pub iters_per_step: Option<usize>,
    /// Time-shift anneal factor in [0, 1] (default 1; 0.5 for LBPS).
    #[serde(default)]
    pub anneal: Option<f64>,
    /// Threads for the rollouts (default 1: sequential, no thread pool).
    #[serde(default = "PlanConfig::d_threads")]
    pub threads: usize,
    /// Explicit initial states, one per episode (e.g. recorded from Gymnasium), applied after
    /// `reset(seed)`.
    #[serde(default)]
    pub initial_states: Option<Vec<Vec<f64>>>,
    /// Keep an RGB frame of every step (for a GIF; frames are not serialised).
    #[serde(default)]
    pub render: bool,
}

impl PlanConfig {
    fn d_env() -> String {
        "Pendulum-v1".into()
    }
    fn d_samples() -> usize {
        64
    }
    fn d_horizon() -> usize {
        30
    }
    fn d_episodes() -> usize {
        1
    }
    fn d_warm() -> usize {
        50
    }
    fn d_threads() -> usize {
        1
    }

    /// Defaults (K = 64, H = 30, 50 warm-start iterations) for `method` with `prior`.
    pub fn new(env: &str, method: Method, prior: PriorKind) -> Self {
        Self {
            env: env.to_string(),
            method: MethodConfig::new(method),
            prior: PriorConfig::of(prior),
            samples: 64,
            horizon: 30,
            episodes: 1,
            seed: 0,
            max_steps: None,
            warmstart_iters: 50,
            iters_per_step: None,
            anneal: None,
            threads: 1,
            initial_states: None,
            render: false,
        }
    }

    /// Iterations per step after defaults (LBPS 2, others 1).
    pub fn iters(&self) -> usize {
        self.iters_per_step
            .unwrap_or(if self.method.method == Method::Lbps {
                2
            } else {
                1
            })
    }

    /// Anneal factor after defaults (LBPS 0.5, others 1).
    pub fn anneal_factor(&self) -> f64 {
        self.anneal
            .unwrap_or(if self.method.method == Method::Lbps {
                0.5
            } else {
                1.0
            })
    }

    /// Range checks (method, prior, K ≥ elites, H ≥ 1, anneal in [0, 1], threads ≥ 1, …).
    pub fn validate(&self) -> Result<()> {
        self.method.validate(self.samples)?;
        self.prior.validate()?;
        let bad = |field: &'static str, v: String, reason: &'static str| {
            Err(ControlError::InvalidConfig {
                field,
                value: v,
                reason,
            })
        };
        if self.horizon == 0 {
            return bad("horizon", "0".into(), "must be at least 1");
        }
        if self.episodes == 0 {
            return bad("episodes", "0".into(), "must be at least 1");
        }
        if self.threads == 0 {
            return bad("threads", "0".into(), "must be at least 1");
        }
        if self.iters() == 0 {
            return bad("iters_per_step", "0".into(), "must be at least 1");
        }
        let a = self.anneal_factor();
        if !(0.0..=1.0).contains(&a) {
            return bad("anneal", a.to_string(), "must lie in [0, 1]");
        }
        if self.max_steps == Some(0) {
            return bad("max_steps", "0".into(), "must be at least 1");
        }
        crate::seed_sequence(
            "episodes (seeds seed, seed + 1, …)",
            self.seed,
            self.episodes,
        )?;
        if self.threads > MAX_THREADS {
            return bad(
                "threads",
                self.threads.to_string(),
                "at most 1024 rollout threads",
            );
        }
        if let Some(s) = &self.initial_states {
            if s.len() < self.episodes {
                return bad(
                    "initial_states",
                    s.len().to_string(),
                    "need one state per episode",
                );
            }
        }
        self.check_size(1)
    }

    /// Estimated bytes of one run's buffers for an action dimension `action_dim`: K sampled
    /// sequences of H·d_a actions (with scratch, clipped copies and per-sample rollout state),
    /// the prior's and the M-step's (H·d_a)² covariances, and the per-step / per-episode logs.
    pub fn memory_bytes(&self, action_dim: usize) -> f64 {
        let (k, h) = (
            self.method.population(self.samples, 0) as f64,
            self.horizon as f64,
        );
        let n = h * action_dim.max(1) as f64;
        let per_sample = 4.0 * n + 16.0 + 128.0; // + a model snapshot per sample
        let cov = 6.0 * n * n + 4.0 * h * h;
        let logs = (self.warmstart_iters as f64 + self.episodes as f64)
            * (std::mem::size_of::<EpisodeResult>() as f64 / 8.0);
        8.0 * (k * per_sample + cov + logs)
    }

    /// [`ControlError::TooLarge`] when [`PlanConfig::memory_bytes`] exceeds
    /// [`crate::MEMORY_LIMIT_BYTES`].
    pub fn check_size(&self, action_dim: usize) -> Result<()> {
        crate::check_bytes(
            || {
                format!(
                    "plan with K = {} samples and horizon H = {} (x {action_dim} action dims)",
                    self.samples, self.horizon
                )
            },
            self.memory_bytes(action_dim),
        )
    }
}

/// The most rollout threads a plan may ask for.
pub const MAX_THREADS: usize = 1024;

/// One MPC episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Seed passed to `reset`.
    pub seed: u64,
    /// Undiscounted return.
    pub episode_return: f64,
    /// Steps taken.
    pub length: usize,
    /// Smoothness Sm of the executed actions ([`metrics::smoothness`]).
    pub smoothness: f64,
    /// Power (mean ‖a_t‖).
    pub power: f64,
    /// Mean wall time per planning step (shift + iterations + action choice), milliseconds,
    /// excluding the warm start.
    pub step_ms: f64,
    /// Wall time of the warm start, milliseconds.
    pub warmstart_ms: f64,
    /// Executed actions, one row per step.
    pub actions: Vec<Vec<f64>>,
    /// Inverse temperature of each step's last iteration (`None` for CEM / iCEM).
    pub alpha: Vec<Option<f64>>,
    /// ESS of each step's last iteration.
    pub ess: Vec<f64>,
    /// Count of M-steps that needed the jitter fallback.
    pub fallbacks: usize,
    /// Log of the warm-start iterations (α, ESS, costs).
    pub warmstart_log: Vec<IterStats>,
    /// Frames (when `render`), not serialised.
    #[serde(skip)]
    pub frames: Vec<Frame>,
}

/// Result of `gprl plan`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanResult {
    /// Environment.
    pub env: String,
    /// Method name.
    pub method: String,
    /// Prior name.
    pub prior: String,
    /// Lengthscale of the prior (seconds).
    pub lengthscale: f64,
    /// Samples K.
    pub samples: usize,
    /// Horizon H.
    pub horizon: usize,
    /// Rollout threads.
    pub threads: usize,
    /// Seconds per env step.
    pub dt: f64,
    /// Per-episode results.
    pub episodes: Vec<EpisodeResult>,
    /// Mean return over episodes.
    pub mean_return: f64,
    /// Standard deviation of the return over episodes.
    pub std_return: f64,
    /// Mean smoothness.
    pub mean_smoothness: f64,
    /// Mean power.
    pub mean_power: f64,
    /// Mean time per planning step, milliseconds.
    pub mean_step_ms: f64,
}

/// Cost (−return) of one action sequence `x` (`[H, d]`) rolled out on `env` (consumed state),
/// stopping after the first terminated or truncated step; NaN if the env refuses a step. The
/// single-rollout form of [`EnvDynamics`]'s batched rollouts (same costs, bit for bit).
#[inline]
pub fn rollout_cost(env: &mut dyn Env, x: &[f64], d: usize) -> f64 {
    let mut ret = 0.0;
    for row in x.chunks(d) {
        let a = match Vector::from_slice(row) {
            Ok(v) => Action::Continuous(v),
            Err(_) => return f64::NAN,
        };
        match env.step(&a) {
            Ok(s) => {
                ret += s.reward;
                if s.terminated || s.truncated {
                    break;
                }
            }
            Err(_) => return f64::NAN,
        }
    }
    -ret
}

/// Evaluates batches of action sequences on a [`Dynamics`] model, sequentially or on a private
/// rayon pool: the batch is cut into `threads` contiguous chunks of `⌈K / threads⌉` rows, one
/// [`Dynamics::rollout_costs`] call each, so the costs do not depend on the thread count as long
/// as a row's cost does not depend on the other rows of its chunk.
pub struct Rollouts {
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

impl Rollouts {
    /// `threads == 1`: sequential; otherwise a pool of that many threads.
    pub fn new(threads: usize) -> Self {
        let pool = if threads > 1 {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .ok()
        } else {
            None
        };
        Self { pool, threads }
    }

    /// Costs of `samples` (`[K, H·d]` row-major, `K = costs.len()`) from `model`'s current
    /// state; see [`Dynamics::rollout_costs`].
    pub fn evaluate(&self, model: &dyn Dynamics, samples: &[f64], costs: &mut [f64]) -> Result<()> {
        let k = costs.len();
        match &self.pool {
            Some(pool) if k > 1 => {
                let n = samples.len() / k;
                let chunk = k.div_ceil(self.threads);
                pool.install(|| {
                    samples
                        .par_chunks(chunk * n.max(1))
                        .zip(costs.par_chunks_mut(chunk))
                        .try_for_each(|(xs, cs)| model.rollout_costs(xs, cs))
                })
            }
            _ => model.rollout_costs(samples, costs),
        }
    }
}

/// Run `gprl plan`: `cfg.episodes` MPC episodes on `gprl_envs::make(cfg.env)`.
pub fn plan(cfg: &PlanConfig) -> Result<PlanResult> {
    let name = cfg.env.clone();
    plan_with(cfg, &move || {
        gprl_envs::make(&name).map_err(ControlError::from)
    })
}

/// [`plan`] with a custom env constructor (the env is both the plant and, through
/// [`EnvDynamics`] snapshots, the model).
pub fn plan_with(
    cfg: &PlanConfig,
    make_env: &dyn Fn() -> Result<Box<dyn Env>>,
) -> Result<PlanResult> {
    cfg.validate()?;
    let mut episodes = Vec::new();
    let mut dt = 0.0;
    let seeds = crate::seed_sequence("episodes (seeds seed, seed + 1, …)", cfg.seed, cfg.episodes)?;
    for (e, seed) in seeds.enumerate() {
        let mut env = make_env()?;
        if e == 0 {
            if let gprl_envs::Space::Box { low, .. } = env.action_space() {
                cfg.check_size(low.len())?;
            }
        }
        dt = env.dt();
        env.reset(Some(seed))?;
        if let Some(states) = &cfg.initial_states {
            env.set_state(&states[e])?;
        }
        episodes.push(run_episode(cfg, &mut *env, seed)?);
    }
    let n = episodes.len() as f64;
    let mean = |f: &dyn Fn(&EpisodeResult) -> f64| episodes.iter().map(f).sum::<f64>() / n;
    let mean_return = mean(&|r| r.episode_return);
    let var = episodes
        .iter()
        .map(|r| (r.episode_return - mean_return).powi(2))
        .sum::<f64>()
        / n;
    Ok(PlanResult {
        env: cfg.env.clone(),
        method: cfg.method.method.name().to_string(),
        prior: cfg.prior.kind.name().to_string(),
        lengthscale: cfg.prior.lengthscale,
        samples: cfg.samples,
        horizon: cfg.horizon,
        threads: cfg.threads,
        dt,
        mean_return,
        std_return: var.sqrt(),
        mean_smoothness: mean(&|r| r.smoothness),
        mean_power: mean(&|r| r.power),
        mean_step_ms: mean(&|r| r.step_ms),
        episodes,
    })
}

/// A receding-horizon planner: the search distribution, its buffers and RNG, advanced one
/// control step at a time. The `model` arguments are the dynamics at the plant's current state
/// (an [`EnvDynamics`] snapshot of the plant, or a learned model moved to the plant's state); the
/// action box and step length come from the model given to [`Planner::new`].
pub struct Planner {
    cfg: PlanConfig,
    policy: Policy,
    ws: Workspace,
    rng: ChaCha8Rng,
    lo: Vec<f64>,
    hi: Vec<f64>,
    dt: f64,
    rollouts: Rollouts,
    t: usize,
    /// M-steps that needed the jitter fallback so far.
    pub fallbacks: usize,
}

impl Planner {
    /// A planner for `model`'s action box and step length, seeded by `seed`. Errors on an
    /// invalid `cfg` or an unbounded action box.
    pub fn new(cfg: &PlanConfig, model: &dyn Dynamics, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let (lo, hi) = model.action_bounds();
        if lo.len() != hi.len() || !lo.iter().chain(hi).all(|v| v.is_finite()) {
            return Err(ControlError::UnsupportedActionSpace {
                env: model.name().to_string(),
            });
        }
        let (lo, hi) = (lo.to_vec(), hi.to_vec());
        let dt = model.dt();
        let policy = cfg.prior.build(cfg.horizon, dt, 0, &lo, &hi)?;
        Ok(Self {
            cfg: cfg.clone(),
            policy,
            ws: Workspace::default(),
            rng: ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x00c0_ffee),
            lo,
            hi,
            dt,
            rollouts: Rollouts::new(cfg.threads),
            t: 0,
            fallbacks: 0,
        })
    }

    /// The current search distribution.
    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    fn run_iters(&mut self, model: &dyn Dynamics, iters: usize) -> Result<Option<IterStats>> {
        self.run_iters_from(model, 0, iters)
    }

    fn run_iters_from(
        &mut self,
        model: &dyn Dynamics,
        first: usize,
        iters: usize,
    ) -> Result<Option<IterStats>> {
        let bounds = Some((self.lo.as_slice(), self.hi.as_slice()));
        let mut last = None;
        for i in first..first + iters {
            let k = self.cfg.method.population(self.cfg.samples, i);
            let rollouts = &self.rollouts;
            let mut failed = None;
            let st = {
                let mut eval = |xs: &[f64], cs: &mut [f64]| {
                    if let Err(e) = rollouts.evaluate(model, xs, cs) {
                        cs.fill(f64::NAN);
                        failed.get_or_insert(e);
                    }
                };
                iterate(
                    &mut self.policy,
                    &self.cfg.method,
                    k,
                    i,
                    &mut self.rng,
                    bounds,
                    &mut self.ws,
                    &mut eval,
                )
            };
            if let Some(e) = failed {
                return Err(e);
            }
            let st = st?;
            self.fallbacks += st.fallback as usize;
            last = Some(st);
        }
        Ok(last)
    }

    /// The warm-start iterations at t = 0 on `model`; returns their log.
    pub fn warm_start(&mut self, model: &dyn Dynamics) -> Result<Vec<IterStats>> {
        let mut log = Vec::with_capacity(self.cfg.warmstart_iters);
        for i in 0..self.cfg.warmstart_iters {
            log.extend(self.warm_start_iteration(model, i)?);
        }
        Ok(log)
    }

    /// Warm-start iteration `i` alone (what [`Planner::warm_start`] runs for
    /// `i = 0 … warmstart_iters − 1`), for callers that must answer between iterations (Ctrl-C in
    /// the Python package).
    pub fn warm_start_iteration(
        &mut self,
        model: &dyn Dynamics,
        i: usize,
    ) -> Result<Option<IterStats>> {
        self.run_iters_from(model, i, 1)
    }

    /// One control step on `model` (the dynamics at the plant's current state): time shift
    /// (after the first step), `iters_per_step` iterations, and the action to execute (clipped),
    /// with the last iteration's log.
    pub fn step(&mut self, model: &dyn Dynamics) -> Result<(Vec<f64>, Option<IterStats>)> {
        let d = self.lo.len();
        let n = self.cfg.horizon * d;
        if self.t > 0 {
            self.policy.shift(
                1,
                self.dt,
                self.cfg.anneal_factor(),
                Some((self.lo.as_slice(), self.hi.as_slice())),
            )?;
            self.ws.shift_carry(n, d, 1);
            if matches!(self.cfg.method.method, Method::Cem | Method::Icem) {
                self.policy.reset_covariance();
            }
        }
        let last = self.run_iters(model, self.cfg.iters())?;
        let mut a: Vec<f64> = if self.cfg.method.method == Method::Icem {
            self.ws
                .best(n)
                .map(|(x, _)| x[..d].to_vec())
                .unwrap_or_else(|| self.policy.mean()[..d].to_vec())
        } else {
            match &self.policy {
                Policy::MatrixNormal(m) => (0..d).map(|j| m.mean_fn[j] + m.mean[j]).collect(),
                _ => self.policy.mean()[..d].to_vec(),
            }
        };
        for j in 0..d {
            a[j] = a[j].clamp(self.lo[j], self.hi[j]);
        }
        self.t += 1;
        Ok((a, last))
    }
}

/// One episode of receding-horizon control from the env's current state, planning on the true
/// dynamics ([`EnvDynamics`] snapshots of `env`).
pub fn run_episode(cfg: &PlanConfig, env: &mut dyn Env, seed: u64) -> Result<EpisodeResult> {
    run_episode_with(cfg, env, seed, |plant, _| EnvDynamics::new(plant))
}

/// One episode of receding-horizon control of the plant `env` from its current state, planning
/// on the model `model_at(env, t)` returns before each control step `t = 0, 1, …` (`t` counts the
/// steps taken in this episode; the model of step 0 also serves [`Planner::new`] and the warm
/// start). [`run_episode`] is this with `EnvDynamics::new(env)`; a learned model moves its state
/// to the plant's (e.g. [`crate::dynamics::VectorDynamics`] at `env.state()`).
pub fn run_episode_with<D, F>(
    cfg: &PlanConfig,
    env: &mut dyn Env,
    seed: u64,
    mut model_at: F,
) -> Result<EpisodeResult>
where
    D: Dynamics,
    F: FnMut(&dyn Env, usize) -> Result<D>,
{
    let first = model_at(&*env, 0)?;
    let mut planner = Planner::new(cfg, &first, seed)?;
    let d = planner.lo.len();
    let dt = planner.dt;
    let max_steps = cfg.max_steps.unwrap_or(usize::MAX);
    let t0 = Instant::now();
    let warmstart_log = planner.warm_start(&first)?;
    let warmstart_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut model = Some(first);

    let mut actions = Vec::new();
    let (mut alpha, mut ess) = (Vec::new(), Vec::new());
    let mut frames = Vec::new();
    let mut ret = 0.0;
    let mut plan_time = 0.0;
    let mut t = 0;
    while t < max_steps {
        let tic = Instant::now();
        let m = match model.take() {
            Some(m) => m,
            None => model_at(&*env, t)?,
        };
        let (a, last) = planner.step(&m)?;
        plan_time += tic.elapsed().as_secs_f64();
        if let Some(st) = last {
            alpha.push(st.alpha);
            ess.push(st.ess);
        }
        let step = env.step(&Action::Continuous(Vector::from_slice(&a)?))?;
        ret += step.reward;
        actions.push(a);
        if cfg.render {
            frames.push(env.render());
        }
        t += 1;
        if step.terminated || step.truncated {
            break;
        }
    }
    let flat: Vec<f64> = actions.iter().flatten().copied().collect();
    Ok(EpisodeResult {
        seed,
        episode_return: ret,
        length: t,
        smoothness: metrics::smoothness(&flat, d, dt),
        power: metrics::power(&flat, d),
        step_ms: plan_time * 1e3 / t.max(1) as f64,
        warmstart_ms,
        actions,
        alpha,
        ess,
        fallbacks: planner.fallbacks,
        warmstart_log,
        frames,
    })
}

/// Data for the time-shift figure: a GP posterior (the prior conditioned on a few noisy
/// observations of a smooth action signal) over the old window, and its time shift by
/// `shift_steps` steps.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TimeShiftFigure {
    /// Kernel used.
    pub kernel: TimeKernel,
    /// Old window times.
    pub t_old: Vec<f64>,
    /// Old posterior mean.
    pub mean_old: Vec<f64>,
    /// Old posterior marginal standard deviation.
    pub std_old: Vec<f64>,
    /// New (shifted) window times.
    pub t_new: Vec<f64>,
    /// Shifted mean.
    pub mean_new: Vec<f64>,
    /// Shifted marginal standard deviation.
    pub std_new: Vec<f64>,
    /// Pseudo-observation times.
    pub t_obs: Vec<f64>,
    /// Pseudo-observations.
    pub y_obs: Vec<f64>,
}

/// Configuration of the time-shift figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeShiftConfig {
    /// Prior (a GP kind; default SE with lengthscale 0.5 s).
    pub prior: PriorConfig,
    /// Step length (default 0.05 s).
    pub dt: f64,
    /// Window length in steps (default 30).
    pub horizon: usize,
    /// Shift in steps (default 10).
    pub shift_steps: usize,
    /// Anneal factor (default 1).
    pub anneal: f64,
}

impl Default for TimeShiftConfig {
    fn default() -> Self {
        let mut prior = PriorConfig::of(PriorKind::GpSe);
        prior.lengthscale = 0.5;
        prior.kernel_scale = 1.0;
        Self {
            prior,
            dt: 0.05,
            horizon: 30,
            shift_steps: 10,
            anneal: 1.0,
        }
    }
}

/// Build the time-shift figure data (1-D actions in `[-2, 2]`).
pub fn time_shift_figure(cfg: &TimeShiftConfig) -> Result<TimeShiftFigure> {
    cfg.prior.validate()?;
    if cfg.prior.kind.kernel_kind().is_none() {
        return Err(ControlError::InvalidConfig {
            field: "prior.kind",
            value: cfg.prior.kind.name().into(),
            reason: "the time shift needs a GP (or independent) prior",
        });
    }
    if cfg.dt.is_nan() || cfg.dt <= 0.0 || cfg.horizon == 0 {
        return Err(ControlError::InvalidConfig {
            field: "dt/horizon",
            value: format!("{} / {}", cfg.dt, cfg.horizon),
            reason: "must be positive",
        });
    }
    let policy = cfg.prior.build(cfg.horizon, cfg.dt, 0, &[-2.0], &[2.0])?;
    let Policy::MatrixNormal(mut m) = policy else {
        unreachable!("GP kinds build matrix-normal priors")
    };
    let t_obs: Vec<f64> = (0..cfg.horizon)
        .step_by(4)
        .map(|i| cfg.dt * i as f64)
        .collect();
    let y_obs: Vec<f64> = t_obs
        .iter()
        .map(|t| 1.5 * (2.0 * std::f64::consts::PI * t / 1.2).sin())
        .collect();
    m.condition(&t_obs, &y_obs, 0.01 * m.kernel.variance)?;
    let out = |m: &MatrixNormal| (m.t.clone(), m.full_mean(), m.std());
    let (t_old, mean_old, std_old) = out(&m);
    let mut shifted = m.clone();
    let t_new: Vec<f64> =
        m.t.iter()
            .map(|t| t + cfg.dt * cfg.shift_steps as f64)
            .collect();
    shifted.shift_to(&t_new, cfg.anneal, Some((&[-2.0], &[2.0])))?;
    let (t_new, mean_new, std_new) = out(&shifted);
    Ok(TimeShiftFigure {
        kernel: m.kernel,
        t_old,
        mean_old,
        std_old,
        t_new,
        mean_new,
        std_new,
        t_obs,
        y_obs,
    })
}
