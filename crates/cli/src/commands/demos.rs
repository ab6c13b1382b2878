//! `gprl demos record`: demonstrations for continuous imitation, recorded from an expert into
//! the versioned demonstration file (`gprl_imitation::demos`). Default experts, one per task:
//! the committed SAC actors of Pendulum-v1 and MountainCarContinuous-v0 (`--expert mpc`: MPC on
//! Pendulum's true model); LunarLanderContinuous-v3 has none committed yet (`--expert PATH`: a
//! SAC run folder, its `checkpoint.json`, or an actor file); see
//! `gprl_imitation::demos::experts`. `gprl demos actor` exports a SAC run's actor as the small
//! committed file.

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use gprl_imitation::demos::{expert_for, record, SacActorExpert};
use std::path::PathBuf;

use crate::output::Out;

/// `gprl demos`.
#[derive(Subcommand, Debug)]
pub enum DemosCommand {
    /// Record demonstration episodes from an expert into a new file.
    Record(RecordArgs),
    /// Export a SAC run's actor as a `gprl-sac-actor` file (the committed form of the default
    /// experts).
    Actor(ActorArgs),
}

/// `gprl demos actor`.
#[derive(Args, Debug)]
pub struct ActorArgs {
    /// A SAC run folder (or its checkpoint.json).
    #[arg(long)]
    pub run: PathBuf,
    /// The run's environment.
    #[arg(long)]
    pub env: String,
    /// The actor file to write (must not exist).
    #[arg(long)]
    pub out: PathBuf,
}

/// `gprl demos record`.
#[derive(Args, Debug)]
pub struct RecordArgs {
    /// Environment: Pendulum-v1, MountainCarContinuous-v0, LunarLanderContinuous-v3.
    #[arg(long)]
    pub env: String,
    /// Episodes to record (seeds seed, seed + 1, ...).
    #[arg(long)]
    pub episodes: usize,
    /// The demonstration file to write (must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// The expert: `mpc` (MPC on Pendulum's true model), or a SAC run folder / checkpoint.json
    /// / actor file. Default: the task's committed SAC actor.
    #[arg(long)]
    pub expert: Option<String>,
    /// First episode seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Run `gprl demos`.
pub fn run(c: DemosCommand, out: Out) -> Result<()> {
    match c {
        DemosCommand::Record(a) => run_record(a, out),
        DemosCommand::Actor(a) => run_actor(a, out),
    }
}

fn run_record(a: RecordArgs, out: Out) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if a.out.exists() {
        bail!("{} exists; refusing to overwrite", a.out.display());
    }
    let mut expert = expert_for(&a.env, a.expert.as_deref())?;
    out.progress(format!(
        "recording {} episode(s) of {} on {} (seeds {}..) -> {}",
        a.episodes,
        expert.describe(),
        a.env,
        a.seed,
        a.out.display()
    ));
    let t0 = std::time::Instant::now();
    let d = record(&a.env, expert.as_mut(), a.episodes, a.seed, &mut |i, r| {
        out.progress(format!("episode {i}: return {r:.2}"));
    })?;
    let wall = t0.elapsed().as_secs_f64();
    d.write(&a.out)?;
    let returns: Vec<f64> = d.episodes.iter().map(|e| e.episode_return()).collect();
    let steps: usize = d.episodes.iter().map(|e| e.len()).sum();
    out.say(format!(
        "{} episodes, {steps} steps, mean return {:.2} in {wall:.1} s; wrote {}",
        d.episodes.len(),
        d.mean_return(),
        a.out.display()
    ));
    out.summary(&serde_json::json!({
        "out": a.out, "env": a.env, "expert": d.expert, "episodes": d.episodes.len(),
        "steps": steps, "mean_return": d.mean_return(), "returns": returns, "wall_s": wall,
    }))
}

fn run_actor(a: ActorArgs, out: Out) -> Result<()> {
    let env = gprl_envs::make(&a.env)?;
    let expert = SacActorExpert::load(&a.run, &env.action_space())?;
    // The source names the run: its preset, seed and evaluation, when the folder has them.
    let mut source = a.run.display().to_string();
    if let (Ok(cfg), Ok(s)) = (
        gprl_experiments::results::read_config(&a.run),
        gprl_experiments::results::read_summary(&a.run),
    ) {
        if let Some(e) = &s.eval {
            source = format!(
                "{} seed {} ({}): evaluation {:.1} ± {:.1} over {} episodes",
                cfg.name, cfg.seed, source, e.mean_return, e.std_return, e.episodes
            );
        }
    }
    let file = expert.to_file(&a.env, &source);
    file.write(&a.out)?;
    out.say(format!("wrote {}", a.out.display()));
    out.summary(&serde_json::json!({"out": a.out, "env": a.env, "source": a.run}))
}
