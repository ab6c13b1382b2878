//! `gprl demos record`: demonstrations for continuous imitation, recorded from an expert into
//! the versioned demonstration file (`gprl_imitation::demos`). Default experts, one per task:
//! Pendulum-v1 MPC on the true model (iCEM, GP-SE prior, K = 128, H = 40);
//! MountainCarContinuous-v0 the committed SAC actor
//! `crates/imitation/experts/mountaincarcontinuous-sac-actor.json`; LunarLanderContinuous-v3 has
//! none committed yet (`--expert PATH`: a SAC run folder, its `checkpoint.json`, or an actor
//! file).

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use gprl_imitation::demos::{record, Expert, MpcExpert, SacActorExpert};
use std::path::PathBuf;

use crate::output::Out;

/// The committed MountainCarContinuous SAC actor (the default expert of that task).
const MCC_ACTOR: &str =
    include_str!("../../../imitation/experts/mountaincarcontinuous-sac-actor.json");

/// `gprl demos`.
#[derive(Subcommand, Debug)]
pub enum DemosCommand {
    /// Record demonstration episodes from an expert into a new file.
    Record(RecordArgs),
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
    /// The expert: `mpc` (Pendulum's default), or a SAC run folder / checkpoint.json / actor
    /// file. Default: the task's documented expert.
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
    }
}

fn expert_for(a: &RecordArgs) -> Result<Box<dyn Expert>> {
    let env = gprl_envs::make(&a.env)?;
    let space = env.action_space();
    match a.expert.as_deref() {
        Some("mpc") if a.env == "Pendulum-v1" => Ok(Box::new(MpcExpert::pendulum())),
        Some("mpc") => bail!("--expert mpc is the default of Pendulum-v1 only; for {} pass a SAC run folder or checkpoint", a.env),
        Some(path) => Ok(Box::new(SacActorExpert::load(std::path::Path::new(path), &space)?)),
        None => match a.env.as_str() {
            "Pendulum-v1" => Ok(Box::new(MpcExpert::pendulum())),
            "MountainCarContinuous-v0" => Ok(Box::new(SacActorExpert::from_text(
                MCC_ACTOR,
                "crates/imitation/experts/mountaincarcontinuous-sac-actor.json",
                &space,
            )?)),
            "LunarLanderContinuous-v3" => bail!(
                "no default expert for LunarLanderContinuous-v3 is committed yet: pass --expert PATH (a SAC run folder, e.g. from gprl train --preset lunarlandercontinuous-sac, its checkpoint.json, or a gprl-sac-actor file)"
            ),
            other => bail!("no default expert for {other}: pass --expert PATH (a SAC run folder or checkpoint)"),
        },
    }
}

fn run_record(a: RecordArgs, out: Out) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if a.out.exists() {
        bail!("{} exists; refusing to overwrite", a.out.display());
    }
    let mut expert = expert_for(&a)?;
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
