//! The sweep's report: the finished runs' records through [`crate::rl_compare::build_report`],
//! the one code path of `gprl compare`'s tables and statistical tests, plus the variant that is
//! best by the sweep's metric.

use std::path::Path;

use super::local::finished_results;
use super::plan::Plan;
use super::spec::Metric;
use crate::error::Result;
use crate::rl_compare::{build_report, CompareReport, Interruption};

/// The best variant by the sweep's metric.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Best {
    /// The metric.
    pub metric: Metric,
    /// The variant (a report row's preset field).
    pub variant: String,
    /// Its value.
    pub value: f64,
    /// Seeds it pooled.
    pub seeds: usize,
}

/// The report over every finished run of `plan` in the sweep folder `dir` (`None` when no run
/// has finished), and the best variant by the plan's metric. `interrupted` is set when this
/// invocation was stopped (the tables then say they cover the finished runs only).
pub fn sweep_report(
    dir: &Path,
    plan: &Plan,
    interrupted: Option<Interruption>,
) -> Result<Option<(CompareReport, Option<Best>)>> {
    let runs = finished_results(dir, plan)?;
    if runs.is_empty() {
        return Ok(None);
    }
    let report = build_report(plan.suite, plan.seeds, &plan.variants, runs, interrupted);
    let m = plan.metric;
    let best = report
        .rows
        .iter()
        .filter_map(|r| m.of(r).map(|v| (r, v)))
        .reduce(|a, b| {
            let better = if m.higher_is_better() {
                b.1 > a.1
            } else {
                b.1 < a.1
            };
            if better {
                b
            } else {
                a
            }
        })
        .map(|(r, v)| Best {
            metric: m,
            variant: r.preset.clone(),
            value: v,
            seeds: r.seeds,
        });
    Ok(Some((report, best)))
}
