//! `gprl compare --suite NAME`: the comparison suites behind docs/results.md.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};

use crate::output::Out;

/// Which suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Suite {
    /// Black-box optimisation: 5 test functions x 7 methods (d = 5, K = 100, 50 iterations).
    Blackbox,
    /// MPC: methods x priors on an environment (K = 64, H = 30).
    Mpc,
    /// CartPole-v1: GP-Q (SVGP, DGP), DQN (MLP, linear), random (thesis Tables 4.1, 4.2).
    Cartpole,
    /// LunarLander-v3: the above plus GP-SARSA (DGP) (thesis Tables 4.3, 4.4).
    Lunarlander,
}

/// `gprl compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Suite to run.
    #[arg(long, value_enum)]
    pub suite: Suite,
    /// Seeds per cell (default: blackbox 5, cartpole 10, lunarlander 7).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Training episodes per run (cartpole / lunarlander; default: the thesis budgets).
    #[arg(long)]
    pub train_episodes: Option<u64>,
    /// Evaluation episodes per run (cartpole / lunarlander; default 30).
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// Only these presets, comma separated (cartpole / lunarlander).
    #[arg(long, value_delimiter = ',')]
    pub presets: Option<Vec<String>>,
    /// Measure the wall time to solve: evaluate every N training episodes.
    #[arg(long)]
    pub solve_check_every: Option<u64>,
    /// End a run's training once its solve check passes (needs --solve-check-every).
    #[arg(long, requires = "solve_check_every")]
    pub stop_when_solved: bool,
    /// Keep checking for the whole run and evaluate the policy of the best check (as
    /// Stable-Baselines3's EvalCallback best model; needs --solve-check-every).
    #[arg(long, requires = "solve_check_every")]
    pub keep_best: bool,
    /// Episodes per solve check (default 10).
    #[arg(long, requires = "solve_check_every")]
    pub solve_check_episodes: Option<usize>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Episodes per cell (mpc).
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Environment (mpc).
    #[arg(long, default_value = "Pendulum-v1")]
    pub env: String,
    /// Instead of running, merge the report.json files of earlier cartpole / lunarlander runs
    /// (comma separated) into one report: tables, p-values vs random and figures recomputed.
    #[arg(long, value_delimiter = ',')]
    pub merge: Option<Vec<PathBuf>>,
    /// Output folder (default runs/compare-SUITE).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run a suite.
pub fn run(a: CompareArgs, out: Out) -> Result<()> {
    match a.suite {
        Suite::Blackbox => {
            let dir = a
                .out
                .unwrap_or_else(|| PathBuf::from("runs/compare-blackbox"));
            super::control::compare_blackbox_suite(a.seeds.unwrap_or(5), &dir, out)
        }
        Suite::Mpc => {
            let dir = a.out.unwrap_or_else(|| PathBuf::from("runs/compare-mpc"));
            super::control::compare_mpc_suite(&a.env, a.episodes, &dir, out)
        }
        Suite::Cartpole | Suite::Lunarlander => {
            let (suite, name, seeds) = match a.suite {
                Suite::Cartpole => (
                    gprl_experiments::rl_compare::Suite::Cartpole,
                    "cartpole",
                    10,
                ),
                _ => (
                    gprl_experiments::rl_compare::Suite::Lunarlander,
                    "lunarlander",
                    7,
                ),
            };
            let dir = a
                .out
                .unwrap_or_else(|| PathBuf::from(format!("runs/compare-{name}")));
            super::rl_compare::run(
                super::rl_compare::RlCompareArgs {
                    suite,
                    seeds: a.seeds.unwrap_or(seeds) as u64,
                    episodes: a.train_episodes,
                    eval_episodes: a.eval_episodes,
                    presets: a.presets,
                    solve_check_every: a.solve_check_every,
                    stop_when_solved: a.stop_when_solved,
                    keep_best: a.keep_best,
                    solve_check_episodes: a.solve_check_episodes,
                    threads: a.threads,
                    merge: a.merge,
                    dir,
                },
                out,
            )
        }
    }
}
