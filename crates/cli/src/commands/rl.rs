//! `gprl train | eval | presets`: value-based GP RL (GP-Q / GP-SARSA), DQN and random agents
//! from built-in presets (configs/*.toml) or a config file.

use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use gprl_experiments::config::RunConfig;
use gprl_experiments::presets;
use gprl_experiments::results::{
    eval_run, resume_run, train_and_eval_resumable, Interrupted as Interrupt, RunSummary,
};
use gprl_rl::runner::{Callback, Ctx, FnCallback};

use crate::interrupt::Interrupted;
use crate::output::Out;

/// `gprl train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Built-in preset (see `gprl presets`).
    #[arg(long, conflicts_with = "config")]
    pub preset: Option<String>,
    /// A run config file (TOML, same keys as the presets).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed (overrides the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Training episodes (overrides the config's).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Cap on training env steps.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Evaluation episodes after training (overrides the config's).
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// Run folder (config.toml, episodes.csv, summary.json, checkpoint.json); must not exist or
    /// be empty. Default runs/PRESET-sSEED. Ctrl-C stops the training at the next step and keeps
    /// the partial run there (not evaluated; exit status 130); a SAC run keeps its latest resume
    /// point too, which `--resume` continues.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Finish the interrupted run in this folder from its resume point (`resume.json`), bit for
    /// bit as if it had never stopped; the finished run replaces the folder. Takes no other
    /// config option.
    #[arg(long, conflicts_with_all = ["preset", "config", "seed", "episodes", "max_steps", "eval_episodes", "out"])]
    pub resume: Option<PathBuf>,
    /// Seconds of training between two saved resume points (SAC runs; between episodes).
    #[arg(long, default_value_t = gprl_experiments::results::DEFAULT_RESUME_EVERY_S)]
    pub resume_every: f64,
}

/// `gprl eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A run folder written by `gprl train`.
    #[arg(long)]
    pub run: PathBuf,
    /// Evaluation episodes.
    #[arg(long, default_value_t = 30)]
    pub episodes: usize,
}

/// Load the config of a `train` call.
pub fn load_config(preset: Option<&str>, config: Option<&PathBuf>) -> Result<RunConfig> {
    match (preset, config) {
        (Some(p), None) => Ok(presets::preset_config(p)?),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            RunConfig::from_toml(&text).with_context(|| format!("{}", path.display()))
        }
        (None, None) => bail!("give --preset NAME (see gprl presets) or --config FILE"),
        (Some(_), Some(_)) => bail!("give either --preset or --config, not both"),
    }
}

/// Run `gprl train`.
pub fn run_train(a: TrainArgs, out: Out) -> Result<()> {
    if !(a.resume_every >= 0.0 && a.resume_every.is_finite()) {
        bail!(
            "--resume-every must be a finite number of seconds >= 0, got {}",
            a.resume_every
        );
    }
    if let Some(dir) = &a.resume {
        let cfg = gprl_experiments::results::read_config(dir)?;
        train_config_with(&cfg, dir, out, Some(dir), a.resume_every)?;
        return Ok(());
    }
    let mut cfg = load_config(a.preset.as_deref(), a.config.as_ref())?;
    if let Some(s) = a.seed {
        cfg.seed = s;
    }
    if let Some(e) = a.episodes {
        cfg.episodes = e;
    }
    if let Some(m) = a.max_steps {
        cfg.set_max_steps(m);
    }
    if let Some(e) = a.eval_episodes {
        cfg.eval_episodes = e;
    }
    cfg.validate()?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-s{}", cfg.name, cfg.seed)));
    train_config_with(&cfg, &dir, out, None, a.resume_every)?;
    Ok(())
}

/// Train (and evaluate) `cfg` into the run folder `dir` with a progress bar; prints the summary
/// and returns it. An interrupt (Ctrl-C, SIGTERM) stops the training at its next env step; the
/// partial run is then kept in `dir` and the error is [`Interrupted`], saying what was kept.
pub fn train_config(
    cfg: &RunConfig,
    dir: &std::path::Path,
    out: Out,
) -> Result<gprl_experiments::results::RunSummary> {
    train_config_with(
        cfg,
        dir,
        out,
        None,
        gprl_experiments::results::DEFAULT_RESUME_EVERY_S,
    )
}

/// [`train_config`] that finishes the interrupted run `resume` (its folder, = `dir`) instead of
/// starting a fresh one, saving resume points every `resume_every_s` seconds.
fn train_config_with(
    cfg: &RunConfig,
    dir: &std::path::Path,
    out: Out,
    resume: Option<&std::path::Path>,
    resume_every_s: f64,
) -> Result<gprl_experiments::results::RunSummary> {
    out.progress(format!(
        "training {} on {} (seed {}, {}) -> {}",
        cfg.agent_label(),
        cfg.env,
        cfg.seed,
        match cfg.max_steps {
            Some(m) if m <= cfg.episodes => format!("{m} steps"),
            Some(m) => format!("{} episodes or {m} steps", cfg.episodes),
            None => format!("{} episodes", cfg.episodes),
        },
        dir.display()
    ));
    let pb = if out.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let pb = indicatif::ProgressBar::new(cfg.episodes);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} episodes  {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb.set_prefix(cfg.name.clone());
        pb
    };
    let mut last_returns: std::collections::VecDeque<f64> = std::collections::VecDeque::new();
    let mut cb = FnCallback(|ctx: &Ctx<'_>| {
        if let Some(ep) = ctx.finished {
            last_returns.push_back(ep.episode_return);
            if last_returns.len() > 20 {
                last_returns.pop_front();
            }
            let mean = last_returns.iter().sum::<f64>() / last_returns.len() as f64;
            pb.set_position(ctx.episode + 1);
            pb.set_message(format!(
                "return {:.1} (last-20 mean {mean:.1})  {:.0} steps/s",
                ep.episode_return,
                ctx.step as f64 / ctx.wall_s.max(1e-9)
            ));
        }
        ControlFlow::Continue(())
    });
    let callbacks: &mut [&mut dyn Callback] = &mut [&mut cb];
    // A second interrupt removes the run's temporary folder before it ends the process.
    crate::interrupt::watch_dir(dir.parent().unwrap_or(std::path::Path::new(".")));
    let stop = crate::interrupt::stop_flag();
    let (summary, _) = match resume {
        Some(run) => resume_run(run, callbacks, stop, resume_every_s)?,
        None => train_and_eval_resumable(cfg, Some(dir), callbacks, stop, resume_every_s)?,
    };
    pb.finish_and_clear();
    if let Some(stage) = summary.interrupted {
        return Err(Interrupted(interrupted_run_message(&summary, stage, dir)).into());
    }
    out.say(format!(
        "{} on {}: {} episodes, {} steps in {:.1} s; train return {:.1} ± {:.1} (max {:.1})",
        summary.agent,
        summary.env,
        summary.train_episodes,
        summary.train_steps,
        summary.train_wall_s,
        summary.train_mean_return,
        summary.train_std_return,
        summary.train_max_return
    ));
    if let Some(e) = &summary.eval {
        out.say(format!(
            "evaluation over {} episodes: {:.1} ± {:.1} (max {:.1})",
            e.episodes, e.mean_return, e.std_return, e.max_return
        ));
    }
    if let Some(t) = summary.time_to_solve_s {
        out.say(format!(
            "solved (solve check passed) after {t:.1} s of training"
        ));
    }
    out.say(format!("wrote {}", dir.display()));
    out.summary(&serde_json::json!({ "run": dir, "summary": summary }))?;
    Ok(summary)
}

/// What an interrupted `gprl train` kept and lost, in one line.
fn interrupted_run_message(s: &RunSummary, stage: Interrupt, dir: &std::path::Path) -> String {
    let dir_has_resume_point = dir.join(gprl_experiments::results::RESUME_FILE).is_file();
    let agent = if s.kept_best {
        let ep = s.best_check.as_ref().map_or(0, |c| c.episode + 1);
        format!("the agent of the best solve check (after episode {ep})")
    } else {
        "the agent as it was".to_string()
    };
    let dir = dir.display();
    match stage {
        Interrupt::Training => format!(
            "training stopped after {} steps ({:.1} s); kept the partial run in {dir}: {} \
             finished episode(s) and {agent}, not evaluated (gprl eval --run {dir} evaluates \
             it); lost: {lost}",
            s.train_steps,
            s.train_wall_s,
            s.train_episodes,
            lost = if dir_has_resume_point {
                format!(
                    "only the training since the last resume point (saved every --resume-every \
                     seconds), which gprl train --resume {dir} redoes bit for bit before it \
                     goes on"
                )
            } else {
                "the unfinished episode, the rest of the training and the evaluation \
                 (training cannot be resumed: no resume point was saved)"
                    .to_string()
            },
        ),
        Interrupt::BeforeEvaluation => format!(
            "training was complete ({} episodes, {} steps); kept the run in {dir} with {agent}; \
             lost: the evaluation (gprl eval --run {dir} runs it)",
            s.train_episodes, s.train_steps,
        ),
    }
}

/// Run `gprl eval`.
pub fn run_eval(a: EvalArgs, out: Out) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be at least 1 (the mean return of no episodes is undefined)");
    }
    if !a.run.join("config.toml").is_file() {
        bail!(
            "{} is not a run folder (no config.toml): train one with gprl train",
            a.run.display()
        );
    }
    let r = eval_run(&a.run, a.episodes)?;
    out.say(format!(
        "{}: evaluation over {} episodes: {:.2} ± {:.2} (max {:.2}) in {:.2} s",
        a.run.display(),
        r.episodes,
        r.mean_return,
        r.std_return,
        r.max_return,
        r.wall_s
    ));
    out.summary(&serde_json::json!({
        "run": a.run, "mean_return": r.mean_return, "std_return": r.std_return,
        "max_return": r.max_return, "episodes": r.episodes, "wall_s": r.wall_s,
    }))
}

/// Run `gprl presets`.
pub fn run_presets(out: Out) -> Result<()> {
    let mut rows = Vec::new();
    for (kind, names, command) in [
        ("train", presets::list_presets(), "gprl train --preset"),
        ("mbrl", presets::list_mbrl_presets(), "gprl mbrl --preset"),
    ] {
        if !out.json {
            println!("# {command} NAME");
        }
        for n in &names {
            let d = presets::describe(n)?;
            if !out.json {
                println!("{n:<28} {d}");
            }
            rows.push(serde_json::json!({ "name": n, "kind": kind, "description": d }));
        }
    }
    out.summary(&serde_json::json!({ "presets": rows }))
}
