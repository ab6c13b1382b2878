//! `gprl imitate`: imitation learning. Today the tabular experiment of the CSIL paper
//! (`--tabular`): every method of the reference notebook on the 10 × 10 grid world, the method ×
//! setting table of returns beside the reference values.
//!
//! The continuous methods: `--method csil|bc|iqlearn --env ENV --demos FILE --seed S --out RUN
//! [--steps N]` trains one of `gprl_imitation::continuous`'s agents through gprl's training loop
//! into a run folder (config.toml, checkpoint.json, episodes.csv, updates.csv, summary.json) that
//! `gprl eval --run RUN` evaluates like `gprl train`'s.

use anyhow::{bail, Result};
use clap::Args;
use gprl_experiments::imitation::ImitationRun;
use gprl_imitation::tabular::demos::DemoRng;
use gprl_imitation::tabular::{tabular_table, Method, Setting, TabularConfig, TabularTable};
use std::path::PathBuf;

use crate::output::Out;

/// `gprl imitate`.
#[derive(Args, Debug)]
pub struct ImitateArgs {
    /// The tabular experiment of the CSIL paper (its reference notebook): expert, BC, CSIL,
    /// IQ-Learn, PPIL, GAIL, ME-IRL and classifier IRL on the sparse and dense grid worlds,
    /// evaluated on the nominal and windy dynamics.
    #[arg(long)]
    pub tabular: bool,
    /// Seed of the demonstrations' draws (0 with threefry draws the notebook's episodes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where the demonstrations' draws come from: threefry (JAX's generator, as the notebook)
    /// or chacha8 (the generator of the rest of gprl).
    #[arg(long, default_value = "threefry", value_parser = ["threefry", "chacha8"], requires = "tabular")]
    pub demo_rng: String,
    /// Continuous imitation method: csil, bc or iqlearn.
    #[arg(long, conflicts_with = "tabular", requires_all = ["env", "demos", "out"])]
    pub method: Option<String>,
    /// Environment of the continuous methods (the demonstrations' env).
    #[arg(long)]
    pub env: Option<String>,
    /// Demonstration file (gprl demos record).
    #[arg(long)]
    pub demos: Option<PathBuf>,
    /// Use only the first N demonstrated episodes (default: all).
    #[arg(long)]
    pub n_demos: Option<usize>,
    /// The run folder to write (must not exist or be empty).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Online env steps (CSIL and IQ-Learn; BC runs one evaluation-length rollout budget).
    #[arg(long, default_value_t = 30_000)]
    pub steps: u64,
    /// BC pretraining steps (default 10 000).
    #[arg(long)]
    pub bc_steps: Option<usize>,
    /// Env steps before the first online update (default 1 000).
    #[arg(long)]
    pub learning_starts: Option<u64>,
    /// CSIL's negative reward (minimum-time tasks, e.g. MountainCarContinuous).
    #[arg(long)]
    pub negative_reward: bool,
    /// Fixed entropy coefficient β of the online phase (default 0.01).
    #[arg(long)]
    pub ent_coef: Option<f64>,
    /// Actor Adam learning rate of the online phase (default 3e-4).
    #[arg(long)]
    pub actor_lr: Option<f64>,
    /// CSIL's reward refinement SGD learning rate (default 1e-3; 0 keeps π_R = π_BC).
    #[arg(long)]
    pub reward_lr: Option<f64>,
}

/// `gprl imitate`.
pub fn run(args: ImitateArgs, out: Out) -> Result<()> {
    if args.method.is_some() {
        return run_continuous(args, out);
    }
    if !args.tabular {
        bail!(
            "gprl imitate: pass --tabular (the tabular CSIL experiment) or --method csil|bc|iqlearn --env ENV --demos FILE --seed S --out RUN"
        );
    }
    let cfg = TabularConfig {
        seed: args.seed,
        demo_rng: match args.demo_rng.as_str() {
            "chacha8" => DemoRng::ChaCha8,
            _ => DemoRng::Threefry,
        },
        ..TabularConfig::default()
    };
    out.progress(format!(
        "tabular CSIL (the reference notebook's grid world): {} demonstration episodes, seed {} ({}), 8 methods × 2 tasks",
        cfg.episodes,
        cfg.seed,
        cfg.demo_rng.name()
    ));
    let t0 = std::time::Instant::now();
    let table = tabular_table(&cfg)?;
    out.progress(format!("done in {:.1} s", t0.elapsed().as_secs_f64()));
    report(&table, out)
}

fn cell(t: &gprl_imitation::tabular::table::ReturnTable, m: Method, s: &str) -> Option<f64> {
    t.get(m.name()).and_then(|row| row.get(s)).copied()
}

/// Print the table (text) and the JSON summary.
fn report(t: &TabularTable, out: Out) -> Result<()> {
    let settings: Vec<String> = Setting::ALL.iter().map(|s| s.name()).collect();
    let nominal = ["sparse-nominal", "dense-nominal"];
    out.say("(1 − γ) × expected discounted return from the initial state distribution, as the notebook's table");
    out.say(format!(
        "{:<15} {:>15} {:>13} {:>14} {:>12}   {:>17} {:>16}",
        "method",
        settings[0],
        settings[1],
        settings[2],
        settings[3],
        "ref sparse-nom.",
        "ref dense-nom."
    ));
    for m in Method::ALL {
        let vals: Vec<String> = settings
            .iter()
            .map(|s| cell(&t.table, m, s).map_or("-".into(), |v| format!("{v:.3}")))
            .collect();
        let refs: Vec<String> = nominal
            .iter()
            .map(|s| cell(&t.reference, m, s).map_or("-".into(), |v| format!("{v:.3}")))
            .collect();
        out.say(format!(
            "{:<15} {:>15} {:>13} {:>14} {:>12}   {:>17} {:>16}",
            m.name(),
            vals[0],
            vals[1],
            vals[2],
            vals[3],
            refs[0],
            refs[1]
        ));
    }
    out.say("reference: the notebook re-run on CPU (nominal columns); every method learns on the nominal dynamics, windy only evaluates");
    let mut summary = serde_json::to_value(t)?;
    if let Some(obj) = summary.as_object_mut() {
        obj.insert("experiment".into(), "tabular-csil".into());
    }
    out.summary(&summary)
}

/// `gprl imitate --method ...`: the run file (demonstrations checked against the env) trained
/// into the run folder.
fn run_continuous(a: ImitateArgs, out: Out) -> Result<()> {
    let (Some(method), Some(env), Some(demos), Some(dir)) = (
        a.method.clone(),
        a.env.clone(),
        a.demos.clone(),
        a.out.clone(),
    ) else {
        bail!("--method needs --env, --demos and --out");
    };
    let run = ImitationRun {
        n_demos: a.n_demos,
        steps: a.steps,
        bc_steps: a.bc_steps,
        learning_starts: a.learning_starts,
        negative_reward: a.negative_reward,
        ent_coef: a.ent_coef,
        actor_lr: a.actor_lr,
        reward_lr: a.reward_lr,
        ..ImitationRun::new(&method, &env, demos, a.seed)
    }
    .run_config()?;
    crate::commands::rl::train_config(&run, &dir, out)?;
    Ok(())
}

/// `gprl compare --suite csil`: run (or resume) the suite into `dir`, print its table, write
/// `report.json`, `csil.md` and one learning-curve figure per task (`curves-TASK.svg`: the mean
/// normalised check return over seeds against env steps, one line per method and number of
/// demonstrations).
pub fn compare_csil_suite(
    o: gprl_experiments::imitation::suite::SuiteOptions,
    dir: &std::path::Path,
    out: Out,
) -> Result<()> {
    use gprl_plot::{Chart, Legend, Series};
    out.progress(format!(
        "csil suite: {} at a time, into {}",
        o.threads,
        dir.display()
    ));
    let stop = crate::interrupt::stop_flag();
    let report =
        gprl_experiments::imitation::suite::run_suite(dir, &o, &|line| out.progress(line), stop)?;
    let md = report.to_markdown();
    out.say(md.trim_end());
    super::mbrl::write_atomic(
        &dir.join("report.json"),
        &serde_json::to_string_pretty(&report)?,
    )?;
    super::mbrl::write_atomic(&dir.join("csil.md"), &md)?;
    let mut figures = Vec::new();
    for b in &report.baselines {
        let mut chart = Chart::new(
            format!(
                "{}: normalised return during learning (mean over seeds)",
                b.env
            ),
            "env steps",
            "normalised return",
        )
        .legend(Legend::LowerRight);
        for c in report.cells.iter().filter(|c| c.task == b.task) {
            let label = match c.demos {
                Some(n) => format!("{} ({n} demos)", c.method),
                None => format!("{} (true reward)", c.method),
            };
            let x = c.curve.iter().map(|p| p.0 as f64).collect();
            let y = c.curve.iter().map(|p| p.1).collect();
            chart = chart.with(Series::line(label, x, y));
        }
        let p = dir.join(format!("curves-{}.svg", b.task));
        chart.save(&p)?;
        figures.push(p);
    }
    if crate::interrupt::requested() {
        return Err(crate::interrupt::Interrupted(format!(
            "kept the {} finished run(s) in {} (the report covers those only): run the same \
             command again to finish the suite",
            report.runs.len(),
            dir.display()
        ))
        .into());
    }
    out.summary(&serde_json::json!({ "report": report, "dir": dir, "figures": figures }))
}
