//! `gprl compare --suite cartpole|lunarlander`: every agent of the thesis, seeds in parallel;
//! writes Tables 4.1-4.4 (markdown), the JSON report and figures 4.1 / 4.2 (reward curves),
//! B.4 (ELBO curve) and B.5 (per-action Q posterior at a state).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use gprl_experiments::rl_compare::{
    compare_interruptible, merge, CompareOptions, CompareReport, Suite,
};
use gprl_plot::{Chart, Legend, Series};

use crate::interrupt::Interrupted;
use crate::output::{write_json, write_new_dir, Out};

/// Options from the command line.
pub struct RlCompareArgs {
    /// Suite.
    pub suite: Suite,
    /// Seeds per agent.
    pub seeds: u64,
    /// Override of the training episodes.
    pub episodes: Option<u64>,
    /// Override of the evaluation episodes.
    pub eval_episodes: Option<usize>,
    /// Only these presets.
    pub presets: Option<Vec<String>>,
    /// Solve check every N episodes (time to solve).
    pub solve_check_every: Option<u64>,
    /// End a run's training once its solve check passes.
    pub stop_when_solved: bool,
    /// Evaluate the best checked policy.
    pub keep_best: bool,
    /// Episodes per solve check.
    pub solve_check_episodes: Option<usize>,
    /// Worker threads.
    pub threads: Option<usize>,
    /// Merge these report.json files instead of running.
    pub merge: Option<Vec<PathBuf>>,
    /// Output folder.
    pub dir: PathBuf,
}

/// Run the suite and write the report.
pub fn run(a: RlCompareArgs, out: Out) -> Result<()> {
    let mut opts = CompareOptions::new(a.suite, a.seeds);
    opts.episodes = a.episodes;
    opts.eval_episodes = a.eval_episodes;
    opts.presets = a.presets;
    opts.solve_check_every = a.solve_check_every;
    opts.stop_when_solved = a.stop_when_solved;
    opts.keep_best = a.keep_best;
    opts.solve_check_episodes = a.solve_check_episodes;
    opts.threads = a.threads;
    let t0 = std::time::Instant::now();
    match &a.merge {
        Some(p) => out.progress(format!(
            "compare {:?}: merging {} reports",
            a.suite,
            p.len()
        )),
        None => out.progress(format!(
            "compare {:?}: {} seeds per agent, runs in parallel",
            a.suite, a.seeds
        )),
    }
    let progress = |r: &gprl_experiments::rl_compare::RunResult| {
        let mean = if r.eval_returns.is_empty() {
            f64::NAN
        } else {
            r.eval_returns.iter().sum::<f64>() / r.eval_returns.len() as f64
        };
        eprintln!(
            "  done: {:<28} seed {:>2}: eval mean {:>8.1}, {:>7.1} s train ({} steps)",
            r.preset, r.seed, mean, r.train_wall_s, r.train_steps
        );
    };
    let report = match &a.merge {
        Some(paths) => {
            let mut reports = Vec::with_capacity(paths.len());
            for p in paths {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("cannot read report {}", p.display()))?;
                let r: CompareReport = serde_json::from_str(&text).with_context(|| {
                    format!("{} is not a gprl compare report.json", p.display())
                })?;
                if r.suite != a.suite {
                    anyhow::bail!(
                        "{} is a {:?} report, not {:?}",
                        p.display(),
                        r.suite,
                        a.suite
                    );
                }
                reports.push(r);
            }
            merge(reports)?
        }
        None => {
            // A second interrupt removes the report's temporary folder before it ends the process.
            crate::interrupt::watch_dir(a.dir.parent().unwrap_or(Path::new(".")));
            compare_interruptible(&opts, &progress, crate::interrupt::stop_flag())?
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    if let Some(i) = report.interrupted {
        if i.finished == 0 {
            return Err(Interrupted(format!(
                "no run had finished; abandoned the {} run(s) in flight and the {} not started; \
                 nothing written",
                i.abandoned, i.not_started
            ))
            .into());
        }
    }
    let mut md = match &a.merge {
        Some(paths) => format!(
            "{}\nMerged (gprl compare --merge) from: {}.\n",
            report.to_markdown(),
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => format!("{}\nSuite wall time: {wall:.0} s.\n", report.to_markdown()),
    };
    md.push_str(&interruption_note(&report));
    let figures = write_new_dir(&a.dir, "--out", |tmp| write_report_files(tmp, &report, &md))?;
    out.say(md.trim_end());
    if let Some(i) = report.interrupted {
        return Err(Interrupted(format!(
            "kept the {} finished run(s) of {} in {} (report.json, tables.md and figures over \
             those runs only); abandoned the {} run(s) in flight and the {} not started",
            i.finished,
            i.finished + i.abandoned + i.not_started,
            a.dir.display(),
            i.abandoned,
            i.not_started
        ))
        .into());
    }
    out.say(format!("wrote {} ({wall:.0} s)", a.dir.display()));
    out.summary(&serde_json::json!({
        "suite": report.suite, "seeds": report.seeds, "machine": report.machine, "wall_s": wall,
        "out": a.dir, "figures": figures, "rows": report.rows,
    }))
}

/// The line a report of an interrupted suite or sweep ends with ("" when complete).
pub fn interruption_note(report: &CompareReport) -> String {
    match report.interrupted {
        Some(i) => format!(
            "\nInterrupted: {} of {} runs finished; the tables are over those runs only.\n",
            i.finished,
            i.finished + i.abandoned + i.not_started
        ),
        None => String::new(),
    }
}

/// Write a report's files into `dir` (the temporary folder being published): `report.json`,
/// `tables.md` (`md`) and the figures; returns the figures. The one code path of `gprl compare`'s
/// and `gprl sweep run`'s reports.
pub fn write_report_files(dir: &Path, report: &CompareReport, md: &str) -> Result<Vec<PathBuf>> {
    write_json(&dir.join("report.json"), report)?;
    std::fs::write(dir.join("tables.md"), md)
        .with_context(|| format!("cannot write {}", dir.join("tables.md").display()))?;
    figures(report, dir)
}

/// Reward curves (mean over seeds of a 20-episode running mean), ELBO curves, Q posterior.
fn figures(r: &CompareReport, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut curves = Chart::new(
        format!(
            "{:?}: training return (running mean of 20 episodes, mean over the seeds still training)",
            r.suite
        ),
        "episode",
        "return",
    )
    .legend(Legend::LowerRight);
    // One curve per table row (preset): a merged report can hold one agent at two budgets.
    let mut rows: Vec<(String, &str)> = (0..r.rows.len())
        .map(|i| (r.row_label(i), r.rows[i].preset.as_str()))
        .collect();
    rows.sort();
    for (label, preset) in &rows {
        let runs: Vec<&Vec<f64>> = r
            .runs
            .iter()
            .filter(|x| x.preset == *preset)
            .map(|x| &x.train_returns)
            .collect();
        // Runs stopped when solved end early: each episode averages the runs that reached it,
        // up to the longest run that at least half of the seeds reached.
        let mut lens: Vec<usize> = runs.iter().map(|v| v.len()).collect();
        lens.sort_unstable();
        let n = lens.get(lens.len() / 2).copied().unwrap_or(0);
        if n == 0 {
            continue;
        }
        let smoothed: Vec<Vec<f64>> = runs.iter().map(|v| running_mean(v, 20)).collect();
        let at = |i: usize| smoothed.iter().filter_map(move |v| v.get(i).copied());
        let mean: Vec<f64> = (0..n)
            .map(|i| at(i).sum::<f64>() / at(i).count().max(1) as f64)
            .collect();
        let lo: Vec<f64> = (0..n)
            .map(|i| at(i).fold(f64::INFINITY, f64::min))
            .collect();
        let hi: Vec<f64> = (0..n)
            .map(|i| at(i).fold(f64::NEG_INFINITY, f64::max))
            .collect();
        let x = (1..=n).map(|i| i as f64).collect();
        curves = curves.with(Series::line(label.clone(), x, mean).band(lo, hi));
    }
    let mut elbo = Chart::new(
        "GP refits: negative ELBO per datum (figure B.4)",
        "env step",
        "-ELBO / N",
    );
    let mut any_elbo = false;
    for run in r
        .runs
        .iter()
        .filter(|x| !x.neg_elbo.is_empty() && x.seed == 0)
    {
        any_elbo = true;
        let x = run.neg_elbo.iter().map(|p| p.0 as f64).collect();
        let y = run.neg_elbo.iter().map(|p| p.1).collect();
        elbo = elbo.with(Series::line(run.agent.clone(), x, y));
    }
    let mut q = Chart::new(
        "Q posterior per action at the evaluation start state, seed 0 (figure B.5)",
        "Q",
        "density",
    );
    let mut any_q = false;
    for run in r.runs.iter().filter(|x| x.seed == 0) {
        if let Some(qs) = &run.q_at_start {
            if qs.iter().all(|(_, v)| *v > 0.0) {
                any_q = true;
                for (a, (m, v)) in qs.iter().enumerate() {
                    let sd = v.sqrt();
                    let x: Vec<f64> = (0..200)
                        .map(|i| m - 4.0 * sd + 8.0 * sd * i as f64 / 199.0)
                        .collect();
                    let y = x
                        .iter()
                        .map(|t| {
                            (-(t - m).powi(2) / (2.0 * v)).exp()
                                / (sd * (2.0 * std::f64::consts::PI).sqrt())
                        })
                        .collect();
                    q = q.with(Series::line(format!("{} a={a}", run.agent), x, y));
                }
            }
        }
    }
    for ext in ["png", "svg"] {
        let p = dir.join(format!("reward_curves.{ext}"));
        curves.save(&p)?;
        written.push(p);
        if any_elbo {
            let p = dir.join(format!("elbo.{ext}"));
            elbo.save(&p)?;
            written.push(p);
        }
        if any_q {
            let p = dir.join(format!("q_posterior.{ext}"));
            q.save(&p)?;
            written.push(p);
        }
    }
    Ok(written)
}

fn running_mean(v: &[f64], w: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut sum = 0.0;
    for i in 0..v.len() {
        sum += v[i];
        if i >= w {
            sum -= v[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}
