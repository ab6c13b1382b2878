//! Results directories: `config.toml`, `episodes.csv`, `updates.csv`, (`checks.csv`), `summary.json`,
//! `checkpoint.json`. A run is written to a temporary sibling directory and renamed into place,
//! so a target is never partially written; an existing non-empty target is refused.

use crate::config::RunConfig;
use crate::error::{ExpError, Result};
use crate::registry::build_agent;
use gprl_envs::wrappers::RunningMeanStd;
use gprl_rl::runner::{derive_seed, evaluate, return_stats, EvalResult, RunEnv, TrainOutcome};
use std::path::{Path, PathBuf};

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
            eval,
            q_at_start: out.q_at_start.clone(),
        }
    }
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
/// `gprl train`) are removed first. Returns `dir`.
pub fn write_run(
    dir: &Path,
    cfg: &RunConfig,
    out: &TrainOutcome,
    summary: &RunSummary,
) -> Result<PathBuf> {
    if dir.exists() {
        let non_empty = io(dir, std::fs::read_dir(dir))?.next().is_some();
        if non_empty || !dir.is_dir() {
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
    io(parent, std::fs::create_dir_all(parent))?;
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
    let res = (|| -> Result<()> {
        let p = tmp.join("config.toml");
        io(&p, std::fs::write(&p, cfg.to_toml()?))?;
        let mut csv = String::from("episode,return,length,total_steps,wall_s,terminated\n");
        for e in &out.episodes {
            csv.push_str(&format!(
                "{},{},{},{},{:.6},{}\n",
                e.episode, e.episode_return, e.length, e.total_steps, e.wall_s, e.terminated
            ));
        }
        let p = tmp.join("episodes.csv");
        io(&p, std::fs::write(&p, csv))?;
        let mut csv = String::from("step,episode,metric,value\n");
        for u in &out.updates {
            for (k, v) in &u.metrics.values {
                csv.push_str(&format!("{},{},{},{}\n", u.step, u.episode, k, v));
            }
        }
        let p = tmp.join("updates.csv");
        io(&p, std::fs::write(&p, csv))?;
        if !out.checks.is_empty() {
            let mut csv = String::from("episode,total_steps,wall_s,mean_return\n");
            for c in &out.checks {
                csv.push_str(&format!(
                    "{},{},{:.6},{}\n",
                    c.episode, c.steps, c.wall_s, c.mean_return
                ));
            }
            let p = tmp.join("checks.csv");
            io(&p, std::fs::write(&p, csv))?;
        }
        let p = tmp.join("summary.json");
        io(
            &p,
            std::fs::write(&p, serde_json::to_string_pretty(summary)?),
        )?;
        let ck = Checkpoint {
            agent: out.agent.save()?,
            obs_stats: out.obs_stats.clone(),
        };
        let p = tmp.join("checkpoint.json");
        io(&p, std::fs::write(&p, serde_json::to_string(&ck)?))?;
        Ok(())
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if dir.exists() {
        // empty directory: rename(2) replaces it atomically on Linux; remove it elsewhere.
        let _ = std::fs::remove_dir(dir);
    }
    if let Err(e) = std::fs::rename(&tmp, dir) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(ExpError::io(dir, e));
    }
    Ok(dir.to_path_buf())
}

/// Remove the temporary folders `.BASE.tmp-PID-N` that a run of the same name left in `parent`
/// when its process died before the rename (Ctrl-C, a crash). Only folders of processes that no
/// longer exist are removed, and only where that can be told (`/proc`, Linux); elsewhere, and on
/// any error, nothing is touched.
fn remove_stale_temp_dirs(parent: &Path, base: &str) {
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
    Ok(evaluate(
        agent.as_mut(),
        &mut env,
        episodes,
        derive_seed(cfg.seed, "eval"),
    )?)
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
/// The one call behind `gprl train`.
pub fn train_and_eval(
    cfg: &RunConfig,
    out: Option<&Path>,
    callbacks: &mut [&mut dyn gprl_rl::runner::Callback],
) -> Result<(RunSummary, TrainOutcome)> {
    if let Some(dir) = out {
        // fail early, before hours of training
        if dir.exists() && io(dir, std::fs::read_dir(dir))?.next().is_some() {
            return Err(ExpError::RunDir {
                path: dir.display().to_string(),
                why: "exists and is not empty; refusing to overwrite".into(),
            });
        }
    }
    let mut outcome = train(cfg, callbacks)?;
    let eval = if cfg.eval_episodes > 0 {
        let mut env = RunEnv::new(&cfg.train_config())?;
        env.set_stats(outcome.obs_stats.clone())?;
        Some(evaluate(
            outcome.agent.as_mut(),
            &mut env,
            cfg.eval_episodes,
            derive_seed(cfg.seed, "eval"),
        )?)
    } else {
        None
    };
    let summary = RunSummary::new(cfg, &outcome, eval);
    if let Some(dir) = out {
        write_run(dir, cfg, &outcome, &summary)?;
    }
    Ok((summary, outcome))
}
