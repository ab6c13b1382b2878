//! Train / evaluate loops, callbacks, per-episode records and peak memory.
//!
//! The loop is the same for every agent: `act` → `env.step` → `observe` → `update`, with the true
//! final observation passed on termination *and* truncation (never the next episode's first
//! observation — mistake 1 of the original code), and the episode's full return credited to the
//! episode it belongs to (mistake 5). Observations are normalised by
//! [`gprl_envs::NormalizeObservation`] (SB3 `VecNormalize` semantics), updated in training and
//! frozen in evaluation; its statistics are saved with the checkpoint.

use crate::agent::{Agent, Metrics, Mode, Transition};
use crate::config::TrainConfig;
use crate::error::Result;
pub use crate::seeding::derive_seed;
use crate::stats::mean_std;
use gprl_envs::wrappers::RunningMeanStd;
use gprl_envs::{Env, NormalizeObservation, Obs};
use std::ops::ControlFlow;
use std::time::Instant;

/// One finished episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// 0-based episode index.
    pub episode: u64,
    /// Undiscounted return.
    pub episode_return: f64,
    /// Steps in the episode.
    pub length: u64,
    /// Total env steps so far (training).
    pub total_steps: u64,
    /// Wall seconds since the start of training, at the end of this episode.
    pub wall_s: f64,
    /// Whether it ended by termination (false: truncation or a step cap).
    pub terminated: bool,
}

/// One update that changed parameters (for loss / ELBO curves).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateRecord {
    /// Env step at which the update happened.
    pub step: u64,
    /// Episode during which it happened.
    pub episode: u64,
    /// What the agent reported (`loss`, `neg_elbo`, `epsilon`, `lr`, ...).
    pub metrics: Metrics,
}

/// What callbacks see.
#[derive(Clone, Debug)]
pub struct Ctx<'a> {
    /// Env steps so far.
    pub step: u64,
    /// Current episode (0-based).
    pub episode: u64,
    /// Return of the current episode so far.
    pub episode_return: f64,
    /// Metrics of this step's update.
    pub metrics: &'a Metrics,
    /// Wall seconds since training started.
    pub wall_s: f64,
    /// The episode that just ended, on the step that ended it.
    pub finished: Option<&'a EpisodeRecord>,
}

/// Training hook (progress bars, checkpoints, custom early stops).
pub trait Callback {
    /// Called after every training step; `Break` ends training right after this step (every
    /// callback of the step still runs). The step's transition has been observed and its update
    /// run, as for any step; the current episode's solve check does not run. An episode the step
    /// ended is recorded as usual (`ctx.finished`); a partial one is not recorded in
    /// [`TrainOutcome::episodes`] (its steps count in [`TrainOutcome::steps`]) and the agent's
    /// `end_episode` is not called for it.
    fn on_step(&mut self, ctx: &Ctx<'_>) -> ControlFlow<()>;

    /// Called after every solve check with its record (`steps`, `mean_return`); `Break` ends
    /// training right after the check (every callback of the check still runs): what a
    /// hyperparameter search's pruner uses (the Optuna search of docs/design/sweeps.md). The
    /// run then ends as if its step budget were spent: the episode is recorded, the best check
    /// kept (`keep_best`), and the run is evaluated. Default: continue.
    fn on_check(&mut self, check: &CheckRecord) -> ControlFlow<()> {
        let _ = check;
        ControlFlow::Continue(())
    }
}

/// A callback from a closure.
pub struct FnCallback<F: FnMut(&Ctx<'_>) -> ControlFlow<()>>(pub F);
impl<F: FnMut(&Ctx<'_>) -> ControlFlow<()>> Callback for FnCallback<F> {
    fn on_step(&mut self, ctx: &Ctx<'_>) -> ControlFlow<()> {
        (self.0)(ctx)
    }
}

/// Evaluation result (what `gprl eval --json` prints).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalResult {
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of the returns (ddof 0).
    pub std_return: f64,
    /// Best return.
    pub max_return: f64,
    /// Number of episodes.
    pub episodes: usize,
    /// Wall seconds of the evaluation.
    pub wall_s: f64,
    /// Every episode's return.
    pub returns: Vec<f64>,
    /// Every episode's length.
    pub lengths: Vec<u64>,
}

/// One solve check during training.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CheckRecord {
    /// Training episode after which the check ran (0-based).
    pub episode: u64,
    /// Training env steps at the check.
    pub steps: u64,
    /// Training wall seconds at the check (checks excluded).
    pub wall_s: f64,
    /// Mean return of the check's episodes.
    pub mean_return: f64,
}

/// Everything a training run produced.
pub struct TrainOutcome {
    /// The trained agent.
    pub agent: Box<dyn Agent>,
    /// Observation normalisation statistics (if normalisation was on).
    pub obs_stats: Option<RunningMeanStd>,
    /// Per-episode records of the finished episodes (a callback's `Break` within an episode
    /// leaves that episode out; see [`Callback::on_step`]).
    pub episodes: Vec<EpisodeRecord>,
    /// Updates that changed parameters.
    pub updates: Vec<UpdateRecord>,
    /// Training wall seconds (solve-check evaluations excluded).
    pub wall_s: f64,
    /// Training env steps.
    pub steps: u64,
    /// Wall seconds of training until the solve check first passed.
    pub time_to_solve_s: Option<f64>,
    /// Steps until the solve check first passed.
    pub steps_to_solve: Option<u64>,
    /// Every solve check of the run, in order.
    pub checks: Vec<CheckRecord>,
    /// The check with the best mean return (the first of equals).
    pub best_check: Option<CheckRecord>,
    /// Whether the returned agent is the best check's policy (`solve_check.keep_best`).
    pub kept_best: bool,
    /// Peak resident memory of this process (VmHWM, MiB) at the end of training. Shared by all
    /// runs of a process: with seeds in parallel it is the process's peak, not the run's.
    pub peak_mem_mib: Option<f64>,
    /// Per-action Q posterior (mean, variance) at the first observation of the last evaluation
    /// state used (the reset state of seed + 1); for figure B.5.
    pub q_at_start: Option<Vec<(f64, f64)>>,
}

/// Peak resident set size of this process in MiB (`VmHWM` of `/proc/self/status`), if readable.
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The environment of a run: registered env (plus the test chain `"Chain-v0"`), wrapped in
/// observation normalisation when the config asks for it.
pub enum RunEnv {
    /// Raw observations.
    Raw(Box<dyn Env>),
    /// Normalised observations.
    Normalized(NormalizeObservation<Box<dyn Env>>),
}

impl RunEnv {
    /// Build the env of `cfg`.
    pub fn new(cfg: &TrainConfig) -> Result<Self> {
        let env: Box<dyn Env> = if cfg.env == "Chain-v0" {
            Box::new(crate::chain::ChainEnv::new(6, 0.2, 50))
        } else {
            gprl_envs::make(&cfg.env)?
        };
        Ok(match &cfg.normalize {
            None => RunEnv::Raw(env),
            Some(n) => RunEnv::Normalized(NormalizeObservation::new(env, n.clone())?),
        })
    }
    /// As a `dyn Env`.
    pub fn env(&mut self) -> &mut dyn Env {
        match self {
            RunEnv::Raw(e) => e.as_mut(),
            RunEnv::Normalized(e) => e,
        }
    }
    /// Freeze (`false`) or resume (`true`) normalisation statistics.
    pub fn set_training(&mut self, training: bool) {
        if let RunEnv::Normalized(e) = self {
            e.set_training(training);
        }
    }
    /// Current statistics.
    pub fn stats(&self) -> Option<RunningMeanStd> {
        match self {
            RunEnv::Raw(_) => None,
            RunEnv::Normalized(e) => Some(e.stats().clone()),
        }
    }
    /// Replace statistics (from a checkpoint).
    pub fn set_stats(&mut self, s: Option<RunningMeanStd>) -> Result<()> {
        if let (RunEnv::Normalized(e), Some(s)) = (self, s) {
            e.set_stats(s)?;
        }
        Ok(())
    }
}

/// Run `episodes` evaluation episodes (`Mode::Evaluate`, nothing learned, statistics frozen).
/// The env is reset with `seed` first, then continues its RNG stream (Gymnasium convention).
pub fn evaluate(
    agent: &mut dyn Agent,
    env: &mut RunEnv,
    episodes: usize,
    seed: u64,
) -> Result<EvalResult> {
    let start = Instant::now();
    env.set_training(false);
    // (sized by the caller's count: reserved up to a bound, grown past it)
    let mut returns = Vec::with_capacity(episodes.min(4096));
    let mut lengths = Vec::with_capacity(episodes.min(4096));
    for ep in 0..episodes {
        let mut obs = env.env().reset(if ep == 0 { Some(seed) } else { None })?;
        let (mut ret, mut len) = (0.0, 0u64);
        loop {
            let a = agent.act(&obs, Mode::Evaluate)?;
            let st = env.env().step(&a)?;
            ret += st.reward;
            len += 1;
            obs = st.obs;
            if st.terminated || st.truncated {
                break;
            }
        }
        returns.push(ret);
        lengths.push(len);
    }
    let (m, s) = mean_std(&returns);
    let max = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok(EvalResult {
        mean_return: m,
        std_return: s,
        max_return: max,
        episodes,
        wall_s: start.elapsed().as_secs_f64(),
        returns,
        lengths,
    })
}

/// Train an agent for `cfg.episodes` episodes (or `cfg.max_steps` steps) on a fresh [`RunEnv`]
/// of `cfg`. `make_agent` builds the agent for that env (its observation and action spaces);
/// agent registries above this crate pass their constructor here, with their own error type
/// (anything an [`crate::RlError`] converts into).
pub fn train<F, E>(
    cfg: &TrainConfig,
    make_agent: F,
    callbacks: &mut [&mut dyn Callback],
) -> std::result::Result<TrainOutcome, E>
where
    F: FnOnce(&mut dyn Env) -> std::result::Result<Box<dyn Agent>, E>,
    E: From<crate::RlError>,
{
    train_resumable(cfg, make_agent, callbacks, Resume::none())
}

/// [`train`] that continues from, and saves, [`ResumePoint`]s (see [`train_agent_resumable`]).
pub fn train_resumable<F, E>(
    cfg: &TrainConfig,
    make_agent: F,
    callbacks: &mut [&mut dyn Callback],
    resume: Resume<'_>,
) -> std::result::Result<TrainOutcome, E>
where
    F: FnOnce(&mut dyn Env) -> std::result::Result<Box<dyn Agent>, E>,
    E: From<crate::RlError>,
{
    cfg.validate()?;
    let mut env = RunEnv::new(cfg)?;
    let agent = make_agent(env.env())?;
    let mut out = train_agent_resumable(cfg, agent, &mut env, callbacks, resume)?;
    // Q posterior at a fixed start state (figure B.5): the first state of the evaluation seed.
    env.set_training(false);
    let obs = env
        .env()
        .reset(Some(derive_seed(cfg.seed, "eval")))
        .map_err(crate::RlError::from)?;
    out.q_at_start = out.agent.q_values(&obs)?;
    Ok(out)
}

/// Where a training run stands between two episodes: everything the loop needs to continue as
/// if it had never stopped — the agent's whole training state ([`Agent::save_training`]), the
/// env's random-number state, the observation statistics, the records so far and the counters.
/// Training resumed from it ([`train_agent_resumable`]) gives the same episodes, updates and
/// agent, bit for bit, as the uninterrupted run (wall times aside).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ResumePoint {
    /// The episode to run next (0-based).
    pub next_episode: u64,
    /// Env steps so far.
    pub steps: u64,
    /// Training wall seconds so far (solve checks excluded).
    pub wall_s: f64,
    /// The finished episodes.
    pub episodes: Vec<EpisodeRecord>,
    /// The updates so far.
    pub updates: Vec<UpdateRecord>,
    /// The solve checks so far.
    pub checks: Vec<CheckRecord>,
    /// The best check so far.
    pub best_check: Option<CheckRecord>,
    /// With `keep_best`: the best check's agent state and observation statistics.
    pub best_state: Option<(serde_json::Value, Option<RunningMeanStd>)>,
    /// Training seconds until the solve check first passed.
    pub time_to_solve_s: Option<f64>,
    /// Steps until the solve check first passed.
    pub steps_to_solve: Option<u64>,
    /// The training env's random-number state (what its next `reset(None)` continues from).
    pub env_rng: Option<gprl_envs::RngState>,
    /// The training env's observation statistics.
    pub obs_stats: Option<RunningMeanStd>,
    /// The agent's whole training state.
    pub agent: serde_json::Value,
}

/// What receives the [`ResumePoint`]s of a run (the caller writes them).
pub type ResumeSink<'a> = &'a mut dyn FnMut(&ResumePoint) -> Result<()>;

/// How a training run saves and continues [`ResumePoint`]s.
pub struct Resume<'a> {
    /// The point to continue from; `None` starts a fresh run.
    pub from: Option<ResumePoint>,
    /// Called between episodes, at most once every `every_s` seconds of training, with the
    /// point to save (the caller writes it); `None` saves nothing.
    pub sink: Option<ResumeSink<'a>>,
    /// Seconds of training between two saved points (0: after every episode).
    pub every_s: f64,
}

impl Resume<'_> {
    /// A fresh run that saves nothing.
    pub fn none() -> Self {
        Resume {
            from: None,
            sink: None,
            every_s: f64::INFINITY,
        }
    }
}

/// The training loop on a given agent and env; the agent comes back in the outcome.
pub fn train_agent(
    cfg: &TrainConfig,
    agent: Box<dyn Agent>,
    env: &mut RunEnv,
    callbacks: &mut [&mut dyn Callback],
) -> Result<TrainOutcome> {
    train_agent_resumable(cfg, agent, env, callbacks, Resume::none())
}

/// [`train_agent`] that continues from `resume.from` (an agent and env built from the same
/// config, then given the point's state) and hands [`ResumePoint`]s to `resume.sink`. An agent
/// without a training state ([`Agent::save_training`] = `None`) cannot save or resume: a sink
/// or a point is then a typed error before any step.
pub fn train_agent_resumable(
    cfg: &TrainConfig,
    mut agent: Box<dyn Agent>,
    env: &mut RunEnv,
    callbacks: &mut [&mut dyn Callback],
    mut resume: Resume<'_>,
) -> Result<TrainOutcome> {
    let start = Instant::now();
    let mut excluded = 0.0f64; // seconds spent in solve checks
    let env_seed = derive_seed(cfg.seed, "env");
    let mut eval_env = match &cfg.solve_check {
        Some(_) => Some(RunEnv::new(cfg)?),
        None => None,
    };
    let mut episodes = Vec::new();
    let mut updates = Vec::new();
    let mut steps = 0u64;
    let mut time_to_solve = None;
    let mut steps_to_solve = None;
    let mut checks: Vec<CheckRecord> = Vec::new();
    let mut best_check: Option<CheckRecord> = None;
    // With keep_best: the best check's agent state and normalisation statistics.
    let mut best_state: Option<(serde_json::Value, Option<RunningMeanStd>)> = None;
    let mut first_episode = 0u64;
    let mut wall_before = 0.0f64; // training seconds of the run before this process
    if resume.sink.is_some() && !agent.can_resume() {
        return Err(crate::RlError::Checkpoint(format!(
            "{} cannot save a resumable training state",
            agent.name()
        )));
    }
    if let Some(p) = resume.from.take() {
        agent.load_training(&p.agent)?;
        match &p.env_rng {
            Some(r) => env.env().set_rng_state(r)?,
            None if p.next_episode > 0 => {
                return Err(crate::RlError::Checkpoint(
                    "resume point past episode 0 without the env's random-number state".into(),
                ))
            }
            None => {}
        }
        env.set_stats(p.obs_stats)?;
        first_episode = p.next_episode;
        steps = p.steps;
        wall_before = p.wall_s;
        episodes = p.episodes;
        updates = p.updates;
        checks = p.checks;
        best_check = p.best_check;
        best_state = p.best_state;
        time_to_solve = p.time_to_solve_s;
        steps_to_solve = p.steps_to_solve;
    }
    let wall = |excluded: f64| wall_before + start.elapsed().as_secs_f64() - excluded;
    let mut last_saved = wall(0.0);
    let max_steps = cfg.max_steps.unwrap_or(u64::MAX);
    let mut stop = steps >= max_steps;
    let none = Metrics::none();
    'episodes: for ep in first_episode..cfg.episodes {
        if stop {
            break;
        }
        env.set_training(true);
        let mut obs: Obs = env
            .env()
            .reset(if ep == 0 { Some(env_seed) } else { None })?;
        let (mut ret, mut len) = (0.0, 0u64);
        loop {
            let action = agent.act(&obs, Mode::Explore)?;
            let st = env.env().step(&action)?;
            steps += 1;
            len += 1;
            ret += st.reward;
            let capped = steps >= max_steps;
            let t = Transition {
                obs,
                action,
                reward: st.reward,
                next_obs: st.obs,
                terminated: st.terminated,
                truncated: st.truncated || (capped && !st.terminated),
            };
            agent.observe(&t)?;
            let m = agent.update()?;
            let done = t.done();
            let rec = if done {
                agent.end_episode(ret);
                let r = EpisodeRecord {
                    episode: ep,
                    episode_return: ret,
                    length: len,
                    total_steps: steps,
                    wall_s: wall(excluded),
                    terminated: st.terminated,
                };
                episodes.push(r.clone());
                Some(r)
            } else {
                None
            };
            let wall_s = wall(excluded);
            let ctx = Ctx {
                step: steps,
                episode: ep,
                episode_return: ret,
                metrics: if m.updated { &m } else { &none },
                wall_s,
                finished: rec.as_ref(),
            };
            let mut broke = false;
            for cb in callbacks.iter_mut() {
                if cb.on_step(&ctx).is_break() {
                    broke = true;
                }
            }
            if m.updated {
                updates.push(UpdateRecord {
                    step: steps,
                    episode: ep,
                    metrics: m,
                });
            }
            if broke {
                // A callback's Break ends training right after this step: a partial episode is
                // not recorded, and the current episode's solve check does not run.
                break 'episodes;
            }
            obs = st.obs;
            if done {
                break;
            }
        }
        if let (Some(sc), Some(ee)) = (&cfg.solve_check, eval_env.as_mut()) {
            if (time_to_solve.is_none() || sc.keep_best || sc.keep_checking)
                && (ep + 1) % sc.every_episodes == 0
            {
                let t0 = Instant::now();
                ee.set_stats(env.stats())?;
                let r = evaluate(
                    agent.as_mut(),
                    ee,
                    sc.episodes,
                    derive_seed(cfg.seed, "solve") ^ ep,
                )?;
                let now = wall(excluded);
                let rec = CheckRecord {
                    episode: ep,
                    steps,
                    wall_s: now,
                    mean_return: r.mean_return,
                };
                for cb in callbacks.iter_mut() {
                    if cb.on_check(&rec).is_break() {
                        stop = true;
                    }
                }
                checks.push(rec.clone());
                if best_check
                    .as_ref()
                    .is_none_or(|b| r.mean_return > b.mean_return)
                {
                    best_check = Some(rec);
                    if sc.keep_best {
                        best_state = Some((agent.save()?, env.stats()));
                    }
                }
                excluded += t0.elapsed().as_secs_f64();
                if time_to_solve.is_none() && r.mean_return >= sc.threshold {
                    time_to_solve = Some(now);
                    steps_to_solve = Some(steps);
                    if sc.stop_when_solved {
                        stop = true;
                    }
                }
            }
        }
        if stop || steps >= max_steps {
            break 'episodes;
        }
        if let Some(sink) = resume.sink.as_mut() {
            let now = wall(excluded);
            if ep + 1 < cfg.episodes && now - last_saved >= resume.every_s {
                let t0 = Instant::now();
                let point = ResumePoint {
                    next_episode: ep + 1,
                    steps,
                    wall_s: now,
                    episodes: episodes.clone(),
                    updates: updates.clone(),
                    checks: checks.clone(),
                    best_check: best_check.clone(),
                    best_state: best_state.clone(),
                    time_to_solve_s: time_to_solve,
                    steps_to_solve,
                    env_rng: env.env().rng_state(),
                    obs_stats: env.stats(),
                    agent: agent.save_training()?.unwrap_or(serde_json::Value::Null),
                };
                sink(&point)?;
                // Saving is not training time.
                excluded += t0.elapsed().as_secs_f64();
                last_saved = wall(excluded);
            }
        }
    }
    let wall_s = wall(excluded);
    let mut obs_stats = env.stats();
    let kept_best = best_state.is_some();
    if let Some((state, stats)) = best_state {
        // The run returns (and its checkpoint holds) the best check's policy.
        agent.load(&state)?;
        env.set_stats(stats.clone())?;
        obs_stats = stats;
    }
    Ok(TrainOutcome {
        agent,
        obs_stats,
        episodes,
        updates,
        wall_s,
        steps,
        time_to_solve_s: time_to_solve,
        steps_to_solve,
        checks,
        best_check,
        kept_best,
        peak_mem_mib: peak_memory_mib(),
        q_at_start: None,
    })
}

/// Summary statistics of a list of episode records: (mean, std, max) of returns.
pub fn return_stats(eps: &[EpisodeRecord]) -> (f64, f64, f64) {
    let r: Vec<f64> = eps.iter().map(|e| e.episode_return).collect();
    let (m, s) = mean_std(&r);
    (m, s, r.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

impl std::fmt::Debug for TrainOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainOutcome")
            .field("agent", &self.agent.name())
            .field("episodes", &self.episodes.len())
            .field("steps", &self.steps)
            .field("wall_s", &self.wall_s)
            .finish()
    }
}
