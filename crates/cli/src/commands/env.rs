//! `gprl env list | rollout | render`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use gprl_envs::{PolicyKind, RenderConfig, RolloutConfig};

use crate::output::{ensure_parent, Out};

/// Environment commands.
#[derive(Subcommand, Debug)]
pub enum EnvCommand {
    /// List the registered environments with their spaces and time limits.
    List,
    /// Roll out episodes, one JSON line per step and a summary line per episode.
    Rollout {
        /// Environment name (see `gprl env list`).
        #[arg(long)]
        env: String,
        /// Seed of the first reset and of the random policy.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Physical state set after each reset, comma separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        state: Option<Vec<f64>>,
        /// Fixed action sequence, comma separated (flat for vector actions).
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            conflicts_with = "policy"
        )]
        actions: Option<Vec<f64>>,
        /// Policy: random or heuristic.
        #[arg(long, default_value = "random")]
        policy: PolicyKind,
        /// Number of episodes.
        #[arg(long, default_value_t = 1)]
        episodes: usize,
    },
    /// Render one episode to an animated GIF.
    Render {
        /// Environment name.
        #[arg(long)]
        env: String,
        /// Policy: random or heuristic.
        #[arg(long, default_value = "random")]
        policy: PolicyKind,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output GIF path.
        #[arg(long, default_value = "episode.gif")]
        out: PathBuf,
        /// Keep every n-th frame.
        #[arg(long, default_value_t = 1)]
        frame_skip: usize,
    },
}

/// Run an env command.
pub fn run(cmd: EnvCommand, out: Out) -> Result<()> {
    match cmd {
        EnvCommand::List => {
            let list = gprl_envs::list();
            if !out.json {
                println!(
                    "{:<28} {:<34} {:<28} {:>6}",
                    "name", "observation", "action", "limit"
                );
                for e in &list {
                    println!(
                        "{:<28} {:<34} {:<28} {:>6}",
                        e.name,
                        space_str(&e.observation_space),
                        space_str(&e.action_space),
                        e.max_episode_steps
                    );
                }
            }
            out.summary(&serde_json::json!({ "envs": list }))
        }
        EnvCommand::Rollout {
            env,
            seed,
            state,
            actions,
            policy,
            episodes,
        } => {
            let cfg = RolloutConfig {
                env,
                seed,
                state,
                actions,
                policy,
                episodes,
            };
            let mut err = None;
            let summary = gprl_envs::rollout_with(
                &cfg,
                |s| {
                    if err.is_none() {
                        match serde_json::to_string(s) {
                            Ok(line) => println!("{line}"),
                            Err(e) => err = Some(e),
                        }
                    }
                },
                |e| {
                    if let Ok(line) =
                        serde_json::to_string(&serde_json::json!({ "episode_summary": e }))
                    {
                        println!("{line}");
                    }
                },
            )?;
            if let Some(e) = err {
                return Err(e.into());
            }
            if !out.json {
                eprintln!(
                    "{}: {} episode(s), mean return {:.3}, mean length {:.1}",
                    summary.env, summary.episodes, summary.mean_return, summary.mean_length
                );
            }
            out.summary(&summary)
        }
        EnvCommand::Render {
            env,
            policy,
            seed,
            out: path,
            frame_skip,
        } => {
            ensure_parent(&path)?;
            let cfg = RenderConfig {
                env,
                policy,
                seed,
                out: path.clone(),
                frame_skip,
                ..RenderConfig::default()
            };
            let report = gprl_envs::render_episode(&cfg)
                .with_context(|| format!("rendering {}", path.display()))?;
            out.say(format!(
                "wrote {} ({} frames): return {:.2}, length {}",
                report.out.display(),
                report.frames,
                report.episode_return,
                report.length
            ));
            out.summary(&report)
        }
    }
}

fn space_str(s: &gprl_envs::Space) -> String {
    match s {
        gprl_envs::Space::Discrete { n } => format!("Discrete({n})"),
        gprl_envs::Space::Box { low, .. } => format!("Box({})", low.len()),
    }
}
