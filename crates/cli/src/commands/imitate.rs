//! `gprl imitate`: imitation learning. Today the tabular experiment of the CSIL paper
//! (`--tabular`): every method of the reference notebook on the 10 × 10 grid world, the method ×
//! setting table of returns beside the reference values.
//!
//! The continuous methods will join as `--method csil|bc|iqlearn --env ENV --demos FILE --seed S
//! --out RUN` (fields of [`ImitateArgs`] that conflict with `--tabular`).

use anyhow::{bail, Result};
use clap::Args;
use gprl_imitation::tabular::demos::DemoRng;
use gprl_imitation::tabular::{tabular_table, Method, Setting, TabularConfig, TabularTable};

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
}

/// `gprl imitate`.
pub fn run(args: ImitateArgs, out: Out) -> Result<()> {
    if !args.tabular {
        bail!(
            "gprl imitate: only --tabular exists yet (the tabular CSIL experiment: gprl imitate --tabular [--json] [--seed S]); the continuous methods (--method csil|bc|iqlearn --env ENV --demos FILE) are not implemented yet"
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
