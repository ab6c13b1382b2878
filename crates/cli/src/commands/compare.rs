//! `gprl compare --suite NAME`: the comparison suites behind docs/results.md.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};

use crate::output::{check_dir_writable, Out};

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
    /// Pendulum-v1: SAC (RL-Zoo preset) against random (continuous actions).
    Pendulum,
    /// MountainCarContinuous-v0: SAC with gSDE (RL-Zoo preset) against random.
    Mountaincarcontinuous,
    /// LunarLanderContinuous-v3: SAC (RL-Zoo preset) against random.
    Lunarlandercontinuous,
    /// Model-based RL: the cart-pole swing-up with SIM2GP, SIM2GP + NLM, NLM, GP, ensemble and
    /// the nominal simulator, the same planner (PSRL).
    Mbrl,
    /// Continuous imitation: CSIL, BC, IQ-Learn and SAC on the true reward, per task x
    /// demonstrations x seed (Pendulum 1/5/25 demos x 10 seeds; LunarLanderContinuous and
    /// MountainCarContinuous 5 demos x 5 seeds), normalised returns.
    Csil,
}

/// `gprl compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Suite to run.
    #[arg(long, value_enum)]
    pub suite: Suite,
    /// Seeds per cell (default: blackbox 5, cartpole 10, lunarlander 7, pendulum 10,
    /// mountaincarcontinuous and lunarlandercontinuous 5).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Training episodes per run (RL suites; default: the presets' budgets).
    #[arg(long)]
    pub train_episodes: Option<u64>,
    /// Evaluation episodes per run (RL suites; default: the presets', 30 or 10).
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// Only these presets, comma separated (RL suites, mbrl).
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
    /// Worker threads (default: one per core; RL suites, mbrl).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Episodes per cell (mpc; default 10); model-based episodes per run (mbrl; default: the
    /// presets').
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Environment (mpc; default Pendulum-v1).
    #[arg(long)]
    pub env: Option<String>,
    /// Instead of running, merge the report.json files of earlier cartpole / lunarlander runs
    /// (comma separated) into one report: tables, p-values vs random and figures recomputed.
    #[arg(long, value_delimiter = ',')]
    pub merge: Option<Vec<PathBuf>>,
    /// Tasks (csil; comma separated: pendulum, lunarlandercontinuous, mountaincarcontinuous;
    /// default all).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Option<Vec<String>>,
    /// Numbers of demonstrations (csil; comma separated; default: Pendulum 1,5,25, the others 5).
    #[arg(long, value_delimiter = ',')]
    pub demos: Option<Vec<usize>>,
    /// Methods (csil; comma separated: csil, bc, iqlearn, sac; default all).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Online env steps per run (csil; default: Pendulum 3e4, LunarLanderContinuous 3e5,
    /// MountainCarContinuous 5e4).
    #[arg(long)]
    pub steps: Option<u64>,
    /// A task's demonstrator, TASK=EXPERT (csil; EXPERT as `gprl demos record --expert`;
    /// LunarLanderContinuous has no default).
    #[arg(long)]
    pub expert: Vec<String>,
    /// Output folder (default runs/compare-SUITE).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run a suite.
pub fn run(a: CompareArgs, out: Out) -> Result<()> {
    refuse_inapplicable(&a)?;
    match a.suite {
        Suite::Blackbox => {
            let dir = a
                .out
                .unwrap_or_else(|| PathBuf::from("runs/compare-blackbox"));
            check_dir_writable(&dir, "--out")?;
            super::control::compare_blackbox_suite(a.seeds.unwrap_or(5), &dir, out)
        }
        Suite::Mpc => {
            let dir = a.out.unwrap_or_else(|| PathBuf::from("runs/compare-mpc"));
            check_dir_writable(&dir, "--out")?;
            let env = a.env.as_deref().unwrap_or("Pendulum-v1");
            super::control::compare_mpc_suite(env, a.episodes.unwrap_or(10), &dir, out)
        }
        Suite::Mbrl => {
            let dir = a.out.unwrap_or_else(|| PathBuf::from("runs/compare-mbrl"));
            // A folder of an earlier mbrl suite is resumed (its finished runs are reused and its
            // report rewritten); any other non-empty folder is refused.
            if !dir.join("runs").is_dir() {
                check_dir_writable(&dir, "--out")?;
            }
            super::mbrl::compare_suite(
                a.presets,
                a.seeds.unwrap_or(10),
                a.episodes,
                a.threads,
                &dir,
                out,
            )
        }
        Suite::Csil => {
            let dir = a
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs/compare-csil"));
            // A folder of an earlier csil suite is resumed; any other non-empty folder is refused.
            if !dir.join("runs").is_dir() {
                check_dir_writable(&dir, "--out")?;
            }
            let mut experts = std::collections::BTreeMap::new();
            for e in &a.expert {
                let Some((task, path)) = e.split_once('=') else {
                    bail!("--expert {e}: must be TASK=EXPERT (for example lunarlandercontinuous=runs/llc-sac)");
                };
                experts.insert(task.to_string(), path.to_string());
            }
            let threads = a.threads.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            super::imitate::compare_csil_suite(
                gprl_experiments::imitation::suite::SuiteOptions {
                    tasks: a.tasks.clone().unwrap_or_default(),
                    demos: a.demos.clone(),
                    methods: a.methods.clone().unwrap_or_default(),
                    seeds: a.seeds.map(|s| s as u64),
                    steps: a.steps,
                    threads,
                    experts,
                },
                &dir,
                out,
            )
        }
        Suite::Cartpole
        | Suite::Lunarlander
        | Suite::Pendulum
        | Suite::Mountaincarcontinuous
        | Suite::Lunarlandercontinuous => {
            use gprl_experiments::rl_compare::Suite as S;
            let (suite, seeds) = match a.suite {
                Suite::Cartpole => (S::Cartpole, 10),
                Suite::Lunarlander => (S::Lunarlander, 7),
                Suite::Pendulum => (S::Pendulum, 10),
                Suite::Mountaincarcontinuous => (S::Mountaincarcontinuous, 5),
                _ => (S::Lunarlandercontinuous, 5),
            };
            let name = suite_name(a.suite);
            let dir = a
                .out
                .unwrap_or_else(|| PathBuf::from(format!("runs/compare-{name}")));
            check_dir_writable(&dir, "--out")?;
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

/// The suite's name on the command line.
fn suite_name(s: Suite) -> &'static str {
    match s {
        Suite::Blackbox => "blackbox",
        Suite::Mpc => "mpc",
        Suite::Cartpole => "cartpole",
        Suite::Lunarlander => "lunarlander",
        Suite::Pendulum => "pendulum",
        Suite::Mountaincarcontinuous => "mountaincarcontinuous",
        Suite::Lunarlandercontinuous => "lunarlandercontinuous",
        Suite::Mbrl => "mbrl",
        Suite::Csil => "csil",
    }
}

/// Which suites read an option.
type Reads = fn(Suite) -> bool;

fn rl(s: Suite) -> bool {
    matches!(
        s,
        Suite::Cartpole
            | Suite::Lunarlander
            | Suite::Pendulum
            | Suite::Mountaincarcontinuous
            | Suite::Lunarlandercontinuous
    )
}

/// The suites that read each suite-specific option of `gprl compare` (with whether it was given):
/// one table, from which every suite's refusals and its list of options both come. `--seeds`
/// (all but mpc) and `--out` (all) are not in it.
fn suite_options(a: &CompareArgs) -> [(&'static str, bool, Reads); 16] {
    [
        ("--merge", a.merge.is_some(), rl),
        ("--train-episodes", a.train_episodes.is_some(), rl),
        ("--eval-episodes", a.eval_episodes.is_some(), rl),
        ("--solve-check-every", a.solve_check_every.is_some(), rl),
        ("--stop-when-solved", a.stop_when_solved, rl),
        ("--keep-best", a.keep_best, rl),
        (
            "--solve-check-episodes",
            a.solve_check_episodes.is_some(),
            rl,
        ),
        ("--presets", a.presets.is_some(), |s| {
            rl(s) || s == Suite::Mbrl
        }),
        ("--threads", a.threads.is_some(), |s| {
            rl(s) || matches!(s, Suite::Mbrl | Suite::Csil)
        }),
        ("--episodes", a.episodes.is_some(), |s| {
            matches!(s, Suite::Mpc | Suite::Mbrl)
        }),
        ("--env", a.env.is_some(), |s| s == Suite::Mpc),
        ("--tasks", a.tasks.is_some(), |s| s == Suite::Csil),
        ("--demos", a.demos.is_some(), |s| s == Suite::Csil),
        ("--methods", a.methods.is_some(), |s| s == Suite::Csil),
        ("--steps", a.steps.is_some(), |s| s == Suite::Csil),
        ("--expert", !a.expert.is_empty(), |s| s == Suite::Csil),
    ]
}

/// Options that the chosen suite does not read are refused, naming the suites they apply to and
/// the options the suite takes; zero counts are refused.
fn refuse_inapplicable(a: &CompareArgs) -> Result<()> {
    let suite = suite_name(a.suite);
    let table = suite_options(a);
    if let Some((flag, _, reads)) = table.iter().find(|(_, set, reads)| *set && !reads(a.suite)) {
        let for_: Vec<&str> = Suite::value_variants()
            .iter()
            .filter(|s| reads(**s))
            .map(|s| suite_name(*s))
            .collect();
        let mut takes: Vec<&str> = table
            .iter()
            .filter(|(_, _, reads)| reads(a.suite))
            .map(|(f, _, _)| *f)
            .collect();
        if a.suite != Suite::Mpc {
            takes.push("--seeds");
        }
        takes.push("--out");
        bail!(
            "{flag} does not apply to --suite {suite} (it is for {}; --suite {suite} takes {})",
            for_.join(", "),
            takes.join(", ")
        );
    }
    if a.suite == Suite::Mpc && a.seeds.is_some() {
        bail!("--seeds does not apply to --suite mpc (use --episodes: one seed per episode)");
    }
    for (flag, v) in [
        ("--episodes", a.episodes.map(|e| e as u64)),
        ("--seeds", a.seeds.map(|s| s as u64)),
        ("--threads", a.threads.map(|t| t as u64)),
        ("--steps", a.steps),
    ] {
        if v == Some(0) {
            bail!("{flag} must be at least 1");
        }
    }
    if a.eval_episodes == Some(0) {
        bail!("--eval-episodes must be at least 1 (the tables compare evaluation returns)");
    }
    Ok(())
}
