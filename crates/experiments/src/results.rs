//! Results directories: `config.toml`, `episodes.csv`, `updates.csv`, (`checks.csv`), `summary.json`,
//! `checkpoint.json`. A run is reserved before training as a hidden temporary sibling directory
//! ([`PendingRun`]), written there and renamed into place, so a target is never partially
//! written; an existing non-empty target is refused before the training starts. A run stopped
//! early ([`train_and_eval_interruptible`]) keeps what it has and says so in its summary. A run
//! of an agent with a training state ([`crate::registry::AgentConfig::resumable`]: SAC) also
//! keeps its latest [`ResumePoint`] (`resume.json`, saved between episodes every few minutes),
//! from which [`resume_run`] finishes it, bit for bit as if it had never stopped.

use crate::config::RunConfig;
use crate::error::{ExpError, Result};
use crate::registry::build_agent;
use gprl_envs::wrappers::RunningMeanStd;
use gprl_rl::runner::{
    derive_seed, evaluate, return_stats, EvalResult, Resume, ResumePoint, RunEnv, TrainOutcome,
};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Preset / run name.
    pub name: String,
    /// Agent label (`"GP-Q (SVGP)"`).
    pub agent: String,
    /// Environment.
    pub env: String,
    /// Seed.
    pub seed: u64,
    /// Training episodes run.
    pub train_episodes: usize,
    /// Training env steps.
    pub train_steps: u64,
    /// Training wall seconds.
    pub train_wall_s: f64,
    /// Mean training return.
    pub train_mean_return: f64,
    /// Standard deviation of training returns.
    pub train_std_return: f64,
    /// Best training return.
    pub train_max_return: f64,
    /// Peak resident memory of the process (MiB), if known.
    pub peak_mem_mib: Option<f64>,
    /// Wall seconds until the solve check first passed.
    pub time_to_solve_s: Option<f64>,
    /// Training env steps until the solve check first passed.
    #[serde(default)]
    pub steps_to_solve: Option<u64>,
    /// The solve check with the best mean return (every check is in `checks.csv`).
    #[serde(default)]
    pub best_check: Option<gprl_rl::runner::CheckRecord>,
    /// Whether the run kept the best check's policy (`solve_check.keep_best`): then the
    /// evaluation below and the checkpoint are of that policy.
    #[serde(default)]
    pub kept_best: bool,
    /// Set when the run was stopped before it was complete (a stop request such as Ctrl-C,
    /// [`train_and_eval_interruptible`]); the run then holds the finished episodes and the
    /// agent as it was, and `eval` is `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<Interrupted>,
    /// Evaluation after training, if run.
    pub eval: Option<EvalResult>,
    /// Per-action Q posterior (mean, variance) at the evaluation start state.
    pub q_at_start: Option<Vec<(f64, f64)>>,
}

impl RunSummary {
    /// Summarise a training outcome (and optional evaluation).
    pub fn new(cfg: &RunConfig, out: &TrainOutcome, eval: Option<EvalResult>) -> Self {
        let (m, s, mx) = return_stats(&out.episodes);
        Self {
            name: cfg.name.clone(),
            agent: cfg.agent_label(),
            env: cfg.env.clone(),
            seed: cfg.seed,
            train_episodes: out.episodes.len(),
            train_steps: out.steps,
            train_wall_s: out.wall_s,
            train_mean_return: m,
            train_std_return: s,
            train_max_return: mx,
            peak_mem_mib: out.peak_mem_mib,
            time_to_solve_s: out.time_to_solve_s,
            steps_to_solve: out.steps_to_solve,
            best_check: out.best_check.clone(),
            kept_best: out.kept_best,
            interrupted: None,
            eval,
            q_at_start: out.q_at_start.clone(),
        }
    }
}

/// Where a run was stopped early ([`RunSummary::interrupted`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interrupted {
    /// Training was cut short (after the env step during which the stop came; the unfinished
    /// episode is not recorded); no evaluation.
    Training,
    /// Training was complete; the evaluation was skipped.
    BeforeEvaluation,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    agent: serde_json::Value,
    obs_stats: Option<RunningMeanStd>,
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T> {
    r.map_err(|e| ExpError::io(path, e))
}

/// Write a finished run to `dir` atomically (temp dir + rename). Errors if `dir` exists and is
/// not empty. Temporary folders of the same run name left by dead processes (an interrupted
/// `gprl train`) are removed first. Returns `dir`. The same as [`PendingRun::create`] followed
/// by [`PendingRun::finish`].
pub fn write_run(
    dir: &Path,
    cfg: &RunConfig,
    out: &TrainOutcome,
    summary: &RunSummary,
) -> Result<PathBuf> {
    PendingRun::create(dir, cfg)?.finish(out, summary)
}

/// A run folder being written: reserved before training as a hidden temporary sibling
/// `.NAME.tmp-PID-N/` of `dir` that holds `config.toml` (so a taken or unwritable `dir` is
/// refused before the training, not after it), and published by [`PendingRun::finish`] with one
/// rename, so `dir` is never partially written. Dropped unfinished (an error, a panic unwinding,
/// an abandoned run) it removes its temporary folder; a process killed outright leaves it, and
/// the next run written beside it removes it (its process is gone).
#[derive(Debug)]
pub struct PendingRun {
    dir: PathBuf,
    tmp: PathBuf,
    published: bool,
    /// Publishing replaces an existing run folder (a resumed run).
    replace: bool,
}

/// The file of an unfinished run folder that holds its latest [`ResumePoint`].
pub const RESUME_FILE: &str = "resume.json";

impl PendingRun {
    /// Reserve `dir` for the run of `cfg`: refuse it if it exists and is not an empty directory,
    /// create its parent, remove stale temporary folders of dead processes of the same name and
    /// create the temporary folder with `config.toml` in it.
    pub fn create(dir: &Path, cfg: &RunConfig) -> Result<Self> {
        Self::create_with_config(dir, &cfg.to_toml()?)
    }

    /// [`PendingRun::create`] for any kind of run: `config_toml` is written as the folder's
    /// `config.toml` (e.g. a model-based run's configuration).
    pub fn create_with_config(dir: &Path, config_toml: &str) -> Result<Self> {
        if dir.exists() {
            let non_empty = !dir.is_dir() || io(dir, std::fs::read_dir(dir))?.next().is_some();
            if non_empty {
                return Err(ExpError::RunDir {
                    path: dir.display().to_string(),
                    why: "exists and is not an empty directory; refusing to overwrite".into(),
                });
            }
        }
        let parent = dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| ExpError::RunDir {
            path: dir.display().to_string(),
            why: format!("cannot create {}: {e}", parent.display()),
        })?;
        let base = dir
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "run".into());
        remove_stale_temp_dirs(parent, &base);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let tmp = parent.join(format!(".{base}.tmp-{}-{nanos}", std::process::id()));
        io(&tmp, std::fs::create_dir(&tmp))?;
        let run = Self {
            dir: dir.to_path_buf(),
            tmp,
            published: false,
            replace: false,
        };
        let p = run.tmp.join("config.toml");
        io(&p, std::fs::write(&p, config_toml))?;
        Ok(run)
    }

    /// Reserve a temporary folder for finishing the interrupted run in `dir` (which must hold a
    /// run): [`PendingRun::finish`] then replaces `dir` in one step (the old folder is renamed
    /// aside, the new one into place, the old one removed).
    pub fn create_replacing(dir: &Path, cfg: &RunConfig) -> Result<Self> {
        // Reserve the temporary folder beside an empty stand-in name, then point it at `dir`.
        let parent = dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let base = dir
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "run".into());
        let mut run = Self::create(&parent.join(format!(".{base}.resuming")), cfg)?;
        run.dir = dir.to_path_buf();
        run.replace = true;
        // The old point stays the latest until a newer one is saved (a second interrupt before
        // that publishes it again).
        let old = dir.join(RESUME_FILE);
        if old.is_file() {
            let p = run.tmp.join(RESUME_FILE);
            io(&p, std::fs::copy(&old, &p))?;
        }
        Ok(run)
    }

    /// Write `point` as `resume.json` into the temporary folder, atomically (a file beside it
    /// renamed over it).
    pub fn save_resume_point(&self, point: &ResumePoint) -> Result<()> {
        let p = self.tmp.join(RESUME_FILE);
        let part = self.tmp.join(format!("{RESUME_FILE}.part"));
        io(&part, std::fs::write(&part, serde_json::to_vec(point)?))?;
        io(&p, std::fs::rename(&part, &p))
    }

    /// Remove the resume point (a run that finished needs none).
    fn drop_resume_point(&self) -> Result<()> {
        let p = self.tmp.join(RESUME_FILE);
        if p.exists() {
            io(&p, std::fs::remove_file(&p))?;
        }
        Ok(())
    }

    /// The run folder this will become.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The hidden temporary folder the run is written to until [`PendingRun::finish`].
    pub fn temp_dir(&self) -> &Path {
        &self.tmp
    }

    /// Write the run's files (`episodes.csv`, `updates.csv`, `checks.csv` if there were solve
    /// checks, `summary.json`, `checkpoint.json`) and rename the temporary folder to the run
    /// folder. Errors if the run folder meanwhile became non-empty; the temporary folder is
    /// removed on every error. Returns the run folder.
    pub fn finish(self, out: &TrainOutcome, summary: &RunSummary) -> Result<PathBuf> {
        let files = run_files(out, summary)?;
        if summary.interrupted.is_none() {
            self.drop_resume_point()?;
        }
        self.publish(&files)
    }

    /// Write `files` (name, contents) into the temporary folder and rename it to the run
    /// folder (what [`PendingRun::finish`] does with a training run's files). Errors if the run
    /// folder meanwhile became non-empty; the temporary folder is removed on every error.
    pub fn publish<S: AsRef<str>>(mut self, files: &[(S, String)]) -> Result<PathBuf> {
        let tmp = self.tmp.clone();
        for (name, text) in files {
            let p = tmp.join(name.as_ref());
            io(&p, std::fs::write(&p, text))?;
        }
        let dir = self.dir.clone();
        if self.replace && dir.exists() {
            let old = self.tmp.with_extension("old");
            io(&old, std::fs::rename(&dir, &old))?;
            if let Err(e) = std::fs::rename(&tmp, &dir) {
                let _ = std::fs::rename(&old, &dir);
                return Err(ExpError::io(&dir, e));
            }
            let _ = std::fs::remove_dir_all(&old);
            self.published = true;
            return Ok(dir);
        }
        if dir.exists() {
            // empty directory: rename(2) replaces it atomically on Linux; remove it elsewhere.
            let _ = std::fs::remove_dir(&dir);
        }
        io(&dir, std::fs::rename(&tmp, &dir))?;
        self.published = true;
        Ok(dir)
    }
}

impl Drop for PendingRun {
    fn drop(&mut self) {
        if !self.published {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// The files of a run folder besides `config.toml` ([`RunConfig::to_toml`]), in memory, as
/// (file name, contents): `episodes.csv`, `updates.csv`, `checks.csv` (if there were solve
/// checks), `summary.json` and `checkpoint.json`. [`PendingRun::finish`] writes these; a sweep
/// run on a machine without the output folder ([`crate::sweep::run_planned`]) returns them.
pub fn run_files(out: &TrainOutcome, summary: &RunSummary) -> Result<Vec<(&'static str, String)>> {
    let mut files = Vec::with_capacity(5);
    let mut csv = String::from("episode,return,length,total_steps,wall_s,terminated\n");
    for e in &out.episodes {
        csv.push_str(&format!(
            "{},{},{},{},{:.6},{}\n",
            e.episode, e.episode_return, e.length, e.total_steps, e.wall_s, e.terminated
        ));
    }
    files.push(("episodes.csv", csv));
    let mut csv = String::from("step,episode,metric,value\n");
    for u in &out.updates {
        for (k, v) in &u.metrics.values {
            csv.push_str(&format!("{},{},{},{}\n", u.step, u.episode, k, v));
        }
    }
    files.push(("updates.csv", csv));
    if !out.checks.is_empty() {
        let mut csv = String::from("episode,total_steps,wall_s,mean_return\n");
        for c in &out.checks {
            csv.push_str(&format!(
                "{},{},{:.6},{}\n",
                c.episode, c.steps, c.wall_s, c.mean_return
            ));
        }
        files.push(("checks.csv", csv));
    }
    files.push(("summary.json", serde_json::to_string_pretty(summary)?));
    let ck = Checkpoint {
        agent: out.agent.save()?,
        obs_stats: out.obs_stats.clone(),
    };
    files.push(("checkpoint.json", serde_json::to_string(&ck)?));
    Ok(files)
}

/// Remove the temporary folders `.BASE.tmp-PID-N` that a run of the same name left in `parent`
/// when its process died before the rename (Ctrl-C, a crash). Only folders of processes that no
/// longer exist are removed, and only where that can be told (`/proc`, Linux); elsewhere, and on
/// any error, nothing is touched.
pub(crate) fn remove_stale_temp_dirs(parent: &Path, base: &str) {
    if !Path::new("/proc/self").is_dir() {
        return;
    }
    let prefix = format!(".{base}.tmp-");
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(&prefix)
            .and_then(|rest| rest.split_once('-'))
            .and_then(|(pid, n)| {
                (n.bytes().all(|b| b.is_ascii_digit()) && !n.is_empty())
                    .then(|| pid.parse::<u32>().ok())
                    .flatten()
            })
        else {
            continue;
        };
        let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Read a run's config.
pub fn read_config(dir: &Path) -> Result<RunConfig> {
    let p = dir.join("config.toml");
    if !p.is_file() || !dir.join("checkpoint.json").is_file() {
        return Err(ExpError::RunDir {
            path: dir.display().to_string(),
            why: "not a run directory (config.toml / checkpoint.json missing)".into(),
        });
    }
    RunConfig::from_toml(&io(&p, std::fs::read_to_string(&p))?)
}

/// Read a run's summary.
pub fn read_summary(dir: &Path) -> Result<RunSummary> {
    let p = dir.join("summary.json");
    Ok(serde_json::from_str(&io(&p, std::fs::read_to_string(&p))?)?)
}

/// Read and check `checkpoint.json` of a run with config `cfg`: valid JSON, saved by the agent
/// kind the config trains, finite normalisation statistics (variances non-negative, count
/// positive). Every refusal names the file and, where one is at fault, the field.
fn read_checkpoint(p: &Path, cfg: &RunConfig) -> Result<Checkpoint> {
    let refused = |why: String| ExpError::Checkpoint {
        path: p.display().to_string(),
        why,
    };
    let text = io(p, std::fs::read_to_string(p))?;
    let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| {
        refused(format!(
            "not a valid checkpoint ({e}); truncated or edited?"
        ))
    })?;
    let want = match cfg.agent {
        crate::registry::AgentConfig::Random {} => "random",
        crate::registry::AgentConfig::Dqn(_) => "dqn",
        crate::registry::AgentConfig::Gpq(_) => "gpq",
        crate::registry::AgentConfig::Sac(_) => "sac",
        crate::registry::AgentConfig::Imitation(_) => "imitation",
    };
    match ck.agent.get("agent").and_then(|a| a.as_str()) {
        Some(got) if got == want => {}
        got => {
            return Err(refused(format!(
                "agent = {} but config.toml trains a \"{want}\" agent; refusing to load a checkpoint of another agent kind",
                got.map_or("(missing)".to_string(), |g| format!("\"{g}\""))
            )))
        }
    }
    if let Some(s) = &ck.obs_stats {
        if !(s.count.is_finite() && s.count > 0.0) {
            return Err(refused(format!(
                "obs_stats.count = {}: must be finite and positive",
                s.count
            )));
        }
        for (i, m) in s.mean.iter().enumerate() {
            if !m.is_finite() {
                return Err(refused(format!(
                    "obs_stats.mean[{i}] = {m}: must be finite"
                )));
            }
        }
        for (i, v) in s.var.iter().enumerate() {
            if !(v.is_finite() && *v >= 0.0) {
                return Err(refused(format!(
                    "obs_stats.var[{i}] = {v}: must be finite and non-negative"
                )));
            }
        }
    }
    Ok(ck)
}

/// `gprl eval --run DIR --episodes N`: rebuild the agent from `config.toml`, load
/// `checkpoint.json` (weights and normalisation statistics) and evaluate it for `episodes`
/// episodes on the evaluation seed of the run. Writes nothing. A checkpoint that does not fit
/// the config (another agent kind, invalid statistics, truncated) and `episodes == 0` are
/// refused.
pub fn eval_run(dir: &Path, episodes: usize) -> Result<EvalResult> {
    if episodes == 0 {
        return Err(ExpError::invalid("episodes", 0, "must be at least 1"));
    }
    gprl_rl::config::check_eval_episodes("episodes", episodes)?;
    let mut run = load_run(dir)?;
    let seed = derive_seed(run.config.seed, "eval");
    Ok(evaluate(run.agent.as_mut(), &mut run.env, episodes, seed)?)
}

/// A trained agent reloaded from a run folder (`config.toml` + `checkpoint.json`), with the env
/// of the run (observation normalisation with the saved statistics): what [`eval_run`] and the
/// Python package's `gprl.agents.load_run` act with.
pub struct LoadedRun {
    /// The run's configuration.
    pub config: RunConfig,
    /// The agent, its checkpoint loaded.
    pub agent: Box<dyn gprl_rl::agent::Agent>,
    /// The run's env, normalisation statistics loaded.
    pub env: RunEnv,
}

impl LoadedRun {
    /// A raw observation as the agent sees it (normalised with the run's statistics, if the run
    /// normalised observations).
    pub fn agent_obs(&self, raw: &gprl_envs::Obs) -> gprl_envs::Obs {
        match &self.env {
            RunEnv::Raw(_) => *raw,
            RunEnv::Normalized(e) => e.normalize(raw),
        }
    }
}

/// Rebuild the agent of the run folder `dir` from `config.toml` and load `checkpoint.json`
/// (weights and normalisation statistics). A checkpoint that does not fit the config (another
/// agent kind, invalid statistics, truncated) is refused.
pub fn load_run(dir: &Path) -> Result<LoadedRun> {
    let cfg = read_config(dir)?;
    let p = dir.join("checkpoint.json");
    let ck = read_checkpoint(&p, &cfg)?;
    let refused = |why: String| ExpError::Checkpoint {
        path: p.display().to_string(),
        why,
    };
    let mut env = RunEnv::new(&cfg.train_config())?;
    let mut agent = build_agent(&cfg.agent, cfg.seed, env.env())?;
    agent.load(&ck.agent).map_err(|e| match e {
        gprl_rl::RlError::Checkpoint(why) => refused(why),
        e => refused(e.to_string()),
    })?;
    env.set_stats(ck.obs_stats)
        .map_err(|e| refused(format!("obs_stats: {e}")))?;
    Ok(LoadedRun {
        config: cfg,
        agent,
        env,
    })
}

/// Train the agent of `cfg` (built by the [`crate::registry`]) for `cfg.episodes` episodes (or
/// `cfg.max_steps` steps); no evaluation, nothing written.
pub fn train(
    cfg: &RunConfig,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
) -> Result<TrainOutcome> {
    cfg.validate()?;
    gprl_rl::runner::train(
        &cfg.train_config(),
        |env| build_agent(&cfg.agent, cfg.seed, env),
        callbacks,
    )
}

/// Train `cfg`, evaluate for `cfg.eval_episodes`, and (if `out` is given) write the run.
/// The one call behind `gprl train`; [`train_and_eval_interruptible`] with a stop flag that is
/// never set.
pub fn train_and_eval(
    cfg: &RunConfig,
    out: Option<&Path>,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
) -> Result<(RunSummary, TrainOutcome)> {
    train_and_eval_interruptible(cfg, out, callbacks, &AtomicBool::new(false))
}

/// A training callback that ends training (`Break`) once `flag` is set, for example by a
/// signal handler or another thread; [`StopFlag::fired`] tells whether it did.
#[derive(Debug)]
pub struct StopFlag<'a> {
    flag: &'a AtomicBool,
    fired: bool,
}

impl<'a> StopFlag<'a> {
    /// Watch `flag`.
    pub fn new(flag: &'a AtomicBool) -> Self {
        Self { flag, fired: false }
    }
    /// Whether the callback has ended the training.
    pub fn fired(&self) -> bool {
        self.fired
    }
}

impl gprl_rl::runner::Callback for StopFlag<'_> {
    fn on_step(&mut self, _: &gprl_rl::runner::Ctx<'_>) -> ControlFlow<()> {
        if self.flag.load(Ordering::Relaxed) {
            self.fired = true;
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// [`train_and_eval`] that stops early once `stop` is set (by a signal handler, another thread).
///
/// The run folder `out` (if given) is reserved before training ([`PendingRun`]). Training ends
/// after the env step during which `stop` was set (a [`StopFlag`] callback's `Break`; a solve
/// check under way finishes first): [`Interrupted::Training`]. The evaluation is skipped when
/// `stop` is set before it starts ([`Interrupted::BeforeEvaluation`]; one under way finishes).
/// Either way the summary says [`interrupted`](RunSummary::interrupted) and has no evaluation,
/// and the run folder is written
/// with what the run has: the finished episodes and a checkpoint of the agent as it was (the
/// best check's policy with `keep_best`), which [`eval_run`] loads. For a resumable agent
/// ([`crate::registry::AgentConfig::resumable`]) the folder also holds the latest resume point
/// (saved every `resume_every_s` seconds of training, between episodes), which [`resume_run`]
/// continues; for the others training cannot be resumed.
pub fn train_and_eval_interruptible(
    cfg: &RunConfig,
    out: Option<&Path>,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
    stop: &AtomicBool,
) -> Result<(RunSummary, TrainOutcome)> {
    train_and_eval_resumable(cfg, out, callbacks, stop, DEFAULT_RESUME_EVERY_S)
}

/// Seconds of training between two saved resume points, by default.
pub const DEFAULT_RESUME_EVERY_S: f64 = 300.0;

/// [`train_and_eval_interruptible`] with the interval between resume points.
pub fn train_and_eval_resumable(
    cfg: &RunConfig,
    out: Option<&Path>,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
    stop: &AtomicBool,
    resume_every_s: f64,
) -> Result<(RunSummary, TrainOutcome)> {
    cfg.validate()?;
    // Fail early, before hours of training: the folder is reserved now.
    let pending = out.map(|dir| PendingRun::create(dir, cfg)).transpose()?;
    run_pending(cfg, pending, None, callbacks, stop, resume_every_s)
}

/// Finish the interrupted run in `dir` from its resume point (`resume.json`): the same config,
/// training continued where the point was saved, then the evaluation; the finished run replaces
/// the folder in one step. The result equals, bit for bit, the run that was never interrupted
/// (wall times aside). A folder without a resume point, or of a finished run, is refused.
pub fn resume_run(
    dir: &Path,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
    stop: &AtomicBool,
    resume_every_s: f64,
) -> Result<(RunSummary, TrainOutcome)> {
    let cfg = read_config(dir)?;
    let refused = |why: String| ExpError::RunDir {
        path: dir.display().to_string(),
        why,
    };
    let p = dir.join(RESUME_FILE);
    if !p.is_file() {
        let why = match read_summary(dir) {
            Ok(s) if s.interrupted.is_none() => "holds a finished run; nothing to resume".into(),
            _ if !cfg.agent.resumable() => format!(
                "cannot be resumed: {} saves no training state (only SAC and imitation runs are resumable)",
                cfg.agent_label()
            ),
            _ => format!(
                "has no {RESUME_FILE}: the run stopped before its first resume point \
                 (saved every {resume_every_s} s of training by default)"
            ),
        };
        return Err(refused(why));
    }
    let text = io(&p, std::fs::read(&p))?;
    let point: ResumePoint = serde_json::from_slice(&text)
        .map_err(|e| refused(format!("{RESUME_FILE} does not parse: {e}")))?;
    let pending = PendingRun::create_replacing(dir, &cfg)?;
    run_pending(
        &cfg,
        Some(pending),
        Some(point),
        callbacks,
        stop,
        resume_every_s,
    )
}

/// Train (from `from`, if given), evaluate and publish `pending`, saving resume points into it.
fn run_pending(
    cfg: &RunConfig,
    pending: Option<PendingRun>,
    from: Option<ResumePoint>,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
    stop: &AtomicBool,
    resume_every_s: f64,
) -> Result<(RunSummary, TrainOutcome)> {
    if !(resume_every_s >= 0.0) {
        return Err(ExpError::InvalidConfig {
            field: "resume_every_s".into(),
            value: resume_every_s.to_string(),
            why: "the interval between resume points must be >= 0 seconds".into(),
        });
    }
    let mut stopper = StopFlag::new(stop);
    let mut save_err: Option<ExpError> = None;
    let mut outcome = {
        let mut all: Vec<&mut dyn gprl_rl::runner::Callback> =
            Vec::with_capacity(callbacks.len() + 1);
        for cb in callbacks.iter_mut() {
            all.push(&mut **cb);
        }
        all.push(&mut stopper);
        let mut sink = |point: &ResumePoint| -> gprl_rl::Result<()> {
            if let Some(run) = pending.as_ref() {
                if let Err(e) = run.save_resume_point(point) {
                    let msg = e.to_string();
                    save_err = Some(e);
                    return Err(gprl_rl::RlError::Checkpoint(msg));
                }
            }
            Ok(())
        };
        let saving = pending.is_some() && cfg.agent.resumable();
        let resume = Resume {
            from,
            sink: if saving { Some(&mut sink) } else { None },
            every_s: resume_every_s,
        };
        let r = gprl_rl::runner::train_resumable(
            &cfg.train_config(),
            |env| build_agent(&cfg.agent, cfg.seed, env),
            &mut all,
            resume,
        );
        match (r, save_err.take()) {
            (Ok(o), _) => o,
            (Err(_), Some(e)) => return Err(e),
            (Err(e), None) => return Err(e),
        }
    };
    let mut interrupted = stopper.fired().then_some(Interrupted::Training);
    let eval = if cfg.eval_episodes > 0 && interrupted.is_none() && !stop.load(Ordering::Relaxed) {
        let mut env = RunEnv::new(&cfg.train_config())?;
        env.set_stats(outcome.obs_stats.clone())?;
        Some(evaluate(
            outcome.agent.as_mut(),
            &mut env,
            cfg.eval_episodes,
            derive_seed(cfg.seed, "eval"),
        )?)
    } else {
        if interrupted.is_none() && cfg.eval_episodes > 0 {
            interrupted = Some(Interrupted::BeforeEvaluation);
        }
        None
    };
    let mut summary = RunSummary::new(cfg, &outcome, eval);
    summary.interrupted = interrupted;
    if let Some(run) = pending {
        run.finish(&outcome, &summary)?;
    }
    Ok((summary, outcome))
}
