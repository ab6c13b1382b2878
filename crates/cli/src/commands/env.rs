//! `gprl env list | rollout | render`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;
use gprl_envs::{PolicyKind, RenderConfig, RolloutConfig};

use crate::output::{check_extension, refuse_existing_file, write_new_file, Out};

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
            // Lines go through a fallible write: a closed pipe (`| head`) ends the output
            // quietly instead of panicking in println!.
            let err = std::cell::RefCell::new(None::<anyhow::Error>);
            let emit = |v: &dyn erased_json::Json| {
                if err.borrow().is_some() {
                    return;
                }
                let r = v
                    .line()
                    .map_err(anyhow::Error::from)
                    .and_then(|line| Ok(writeln!(std::io::stdout().lock(), "{line}")?));
                if let Err(e) = r {
                    *err.borrow_mut() = Some(e);
                }
            };
            let summary = gprl_envs::rollout_with(
                &cfg,
                |s| emit(s),
                |e| emit(&serde_json::json!({ "episode_summary": e })),
            )?;
            if let Some(e) = err.into_inner() {
                let broken = e
                    .downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe);
                if broken {
                    return Ok(());
                }
                return Err(e);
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
            check_extension(&path, "--out", &["gif"])?;
            refuse_existing_file(&path, "--out")?;
            let mut report = None;
            write_new_file(&path, "--out", |tmp| {
                let cfg = RenderConfig {
                    env,
                    policy,
                    seed,
                    out: tmp.to_path_buf(),
                    frame_skip,
                    ..RenderConfig::default()
                };
                report = Some(
                    gprl_envs::render_episode(&cfg)
                        .with_context(|| format!("rendering {}", path.display()))?,
                );
                Ok(())
            })?;
            let mut report = report.context("rendering produced no report")?;
            report.out = path.clone();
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

/// Serialising through a trait object (the step records and the episode summaries).
mod erased_json {
    /// A value that can be written as one JSON line.
    pub trait Json {
        /// The value as compact JSON.
        fn line(&self) -> serde_json::Result<String>;
    }
    impl<T: serde::Serialize> Json for T {
        fn line(&self) -> serde_json::Result<String> {
            serde_json::to_string(self)
        }
    }
}

fn space_str(s: &gprl_envs::Space) -> String {
    match s {
        gprl_envs::Space::Discrete { n } => format!("Discrete({n})"),
        gprl_envs::Space::Box { low, .. } => format!("Box({})", low.len()),
    }
}
