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
}

/// `gprl compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Suite to run.
    #[arg(long, value_enum)]
    pub suite: Suite,
    /// Seeds per cell (blackbox).
    #[arg(long, default_value_t = 5)]
    pub seeds: usize,
    /// Episodes per cell (mpc).
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Environment (mpc).
    #[arg(long, default_value = "Pendulum-v1")]
    pub env: String,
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
            super::control::compare_blackbox_suite(a.seeds, &dir, out)
        }
        Suite::Mpc => {
            let dir = a.out.unwrap_or_else(|| PathBuf::from("runs/compare-mpc"));
            super::control::compare_mpc_suite(&a.env, a.episodes, &dir, out)
        }
    }
}
