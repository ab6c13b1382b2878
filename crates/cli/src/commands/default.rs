//! `gprl` with no arguments: a short, real default run, then what to try next.

use std::path::PathBuf;

use anyhow::Result;
use gprl_experiments::presets;
use gprl_rl::config::SolveCheck;

use crate::output::Out;

/// The preset the default run trains.
pub const DEFAULT_PRESET: &str = "cartpole-gpq-svgp-refit";

/// The first `runs/default-N` that does not exist yet (a run folder is never overwritten).
fn fresh_dir() -> PathBuf {
    (1..)
        .map(|n| PathBuf::from(format!("runs/default-{n}")))
        .find(|d| !d.exists())
        .unwrap_or_else(|| PathBuf::from("runs/default"))
}

/// Run the default job: GP-Q (SVGP, refit targets) on CartPole-v1, seed 0, until a solve check
/// (5 evaluation episodes every 5 training episodes, mean ≥ 475) passes, then 30 evaluation
/// episodes (seed 0: 140 episodes, 43 s of training on a quiet 2-core machine; seeds 0-9
/// solve in 1-70 s, docs/results.md).
pub fn run(out: Out) -> Result<()> {
    let mut cfg = presets::preset_config(DEFAULT_PRESET)?;
    cfg.seed = 0;
    cfg.solve_check = Some(SolveCheck {
        every_episodes: 5,
        episodes: 5,
        threshold: 475.0,
        stop_when_solved: true,
        keep_best: false,
        keep_checking: false,
    });
    cfg.validate()?;
    let dir = fresh_dir();
    super::rl::train_config(&cfg, &dir, out)?;
    if !out.json {
        println!();
        println!("Next, try:");
        println!(
            "  gprl eval --run {} --episodes 30         # re-evaluate the saved agent",
            dir.display()
        );
        println!("  gprl presets                                   # every built-in agent");
        println!("  gprl compare --suite cartpole --presets cartpole-gpq-svgp-refit,cartpole-random --seeds 10 --solve-check-every 5 --stop-when-solved");
        println!("  gprl gp step-function                          # exact GP vs SVGP vs deep GP (thesis B.5)");
        println!("  gprl gp fit --data train.csv --target y --model svgp --out model.json");
        println!("  gprl env render --env LunarLander-v3 --policy heuristic --out lander.gif");
        println!("  gprl plan --env Pendulum-v1 --method lbps --prior gp-se --episodes 3 --render pendulum.gif");
        println!("  gprl optimize --function rosenbrock --method lbps --seeds 5");
        println!("  gprl --help");
    }
    Ok(())
}
