//! `gprl compare --suite mbrl`: model-based presets × seeds, in parallel, each run in its own
//! run folder under `DIR/runs/` (a finished folder is read back instead of rerun, so an
//! interrupted suite resumes), and the report: per preset the episodes to solve, the returns
//! per episode, the held-out error and calibration, `d̃` and the wall time.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::config::MbrlRunConfig;
use super::run::{read_summary, run_to_folder, MbrlSummary};
use crate::error::{ExpError, Result};

/// The suite's default presets: the cart-pole swing-up with every model, the same planner.
pub const DEFAULT_PRESETS: [&str; 8] = [
    "cartpole-swingup-sim2gp",
    "cartpole-swingup-sim2gp-nlm",
    "cartpole-swingup-sim2gp-fsvi",
    "cartpole-swingup-nlm",
    "cartpole-swingup-nlm-fsvi",
    "cartpole-swingup-gp",
    "cartpole-swingup-ensemble",
    "cartpole-swingup-nominal",
];

/// One preset's row of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MbrlCell {
    /// Preset.
    pub preset: String,
    /// Plant.
    pub plant: String,
    /// Model.
    pub model: String,
    /// Strategy.
    pub strategy: String,
    /// Seeds run.
    pub seeds: Vec<u64>,
    /// Episodes to solve per seed (`None`: not solved).
    pub episodes_to_solve: Vec<Option<usize>>,
    /// Seeds solved within 3 model-based episodes.
    pub solved_within_3: usize,
    /// Median episodes to solve over the seeds (unsolved seeds count as `episodes + 1`).
    pub median_episodes_to_solve: f64,
    /// Median seconds of interaction to solve over the solved seeds.
    pub median_interaction_s: Option<f64>,
    /// Mean return per episode over seeds (random episodes first).
    pub mean_returns: Vec<f64>,
    /// Mean `d̃` per episode over seeds (NaN for random episodes).
    pub mean_effective_dims: Vec<f64>,
    /// Mean held-out RMSE of the last model.
    pub rmse: Option<f64>,
    /// Mean held-out 95 % coverage of the last model.
    pub coverage95: Option<f64>,
    /// Mean one-step RMSE of the models on the episodes they planned (all model-based
    /// episodes, all seeds): the on-policy held-out error.
    pub episode_rmse: Option<f64>,
    /// Mean 95 % coverage of the models on the episodes they planned.
    pub episode_coverage95: Option<f64>,
    /// Mean `d̃` of the last model.
    pub effective_dim: Option<f64>,
    /// Physical parameters of the plant's simulator.
    pub physical_params: usize,
    /// Median wall seconds per run.
    pub median_wall_s: f64,
}

/// The suite's report (`report.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MbrlReport {
    /// One row per preset.
    pub cells: Vec<MbrlCell>,
    /// The run folders, per preset (seed order).
    pub run_dirs: Vec<Vec<String>>,
}

/// Run `presets` × `seeds` (`threads` runs at a time; `episodes` overrides the presets'
/// model-based episodes) into `dir/runs/PRESET-sSEED`, reusing finished run folders.
pub fn run_suite(
    presets: &[String],
    seeds: &[u64],
    episodes: Option<usize>,
    threads: usize,
    dir: &Path,
    progress: &(dyn Fn(&MbrlSummary, bool) + Sync),
) -> Result<MbrlReport> {
    if presets.is_empty() || seeds.is_empty() {
        return Err(ExpError::invalid(
            "presets / seeds",
            format!("{} / {}", presets.len(), seeds.len()),
            "need at least one of each",
        ));
    }
    let mut jobs: Vec<(usize, MbrlRunConfig, PathBuf)> = Vec::new();
    for (p, name) in presets.iter().enumerate() {
        let base = MbrlRunConfig::from_preset(name)?;
        for &s in seeds {
            let mut cfg = base.clone();
            cfg.seed = s;
            if let Some(e) = episodes {
                cfg.mbrl.episodes = e;
            }
            cfg.validate()?;
            let run_dir = dir.join("runs").join(format!("{}-s{s}", cfg.name));
            jobs.push((p, cfg, run_dir));
        }
    }
    let exec = || -> Vec<Result<(usize, MbrlSummary, PathBuf)>> {
        jobs.par_iter()
            .map(|(p, cfg, run_dir)| {
                if run_dir.join("summary.json").exists() {
                    let s = read_summary(run_dir)?;
                    if s.interrupted {
                        return Err(ExpError::InvalidConfig {
                            field: "out".into(),
                            value: run_dir.display().to_string(),
                            why: "holds an interrupted (partial) run: remove it to rerun it".into(),
                        });
                    }
                    progress(&s, true);
                    return Ok((*p, s, run_dir.clone()));
                }
                let (out, d) = run_to_folder(cfg, run_dir, &mut |_| ControlFlow::Continue(()))?;
                progress(&out.summary, false);
                Ok((*p, out.summary, d))
            })
            .collect()
    };
    let results = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| ExpError::invalid("threads", threads, e.to_string()))?
        .install(exec);
    let mut per: Vec<Vec<(MbrlSummary, PathBuf)>> = vec![Vec::new(); presets.len()];
    for r in results {
        let (p, s, d) = r?;
        per[p].push((s, d));
    }
    let mut cells = Vec::with_capacity(presets.len());
    let mut run_dirs = Vec::with_capacity(presets.len());
    for (name, runs) in presets.iter().zip(per) {
        cells.push(cell(
            name,
            &runs.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>(),
        ));
        run_dirs.push(runs.iter().map(|(_, d)| d.display().to_string()).collect());
    }
    Ok(MbrlReport { cells, run_dirs })
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The report row of `runs` (one preset's seeds).
pub fn cell(preset: &str, runs: &[MbrlSummary]) -> MbrlCell {
    let first = runs.first();
    let episodes = runs
        .iter()
        .map(|r| r.returns.len().saturating_sub(r.random_episodes))
        .max()
        .unwrap_or(0);
    let len = runs.iter().map(|r| r.returns.len()).max().unwrap_or(0);
    let mean_returns = (0..len)
        .map(|t| mean(runs.iter().filter_map(|r| r.returns.get(t).copied())).unwrap_or(f64::NAN))
        .collect();
    let mean_effective_dims = (0..len)
        .map(|t| {
            mean(
                runs.iter()
                    .filter_map(|r| r.effective_dims.get(t).copied().flatten()),
            )
            .unwrap_or(f64::NAN)
        })
        .collect();
    MbrlCell {
        preset: preset.to_string(),
        plant: first.map(|r| r.plant.clone()).unwrap_or_default(),
        model: first.map(|r| r.model.clone()).unwrap_or_default(),
        strategy: first.map(|r| r.strategy.clone()).unwrap_or_default(),
        seeds: runs.iter().map(|r| r.seed).collect(),
        episodes_to_solve: runs.iter().map(|r| r.episodes_to_solve).collect(),
        solved_within_3: runs
            .iter()
            .filter(|r| r.episodes_to_solve.is_some_and(|k| k <= 3))
            .count(),
        median_episodes_to_solve: median(
            runs.iter()
                .map(|r| r.episodes_to_solve.unwrap_or(episodes + 1) as f64)
                .collect(),
        ),
        median_interaction_s: {
            let v: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.interaction_s_to_solve)
                .collect();
            (!v.is_empty()).then(|| median(v))
        },
        mean_returns,
        mean_effective_dims,
        rmse: mean(runs.iter().filter_map(|r| r.final_rmse)),
        coverage95: mean(runs.iter().filter_map(|r| r.final_coverage95)),
        episode_rmse: mean(
            runs.iter()
                .flat_map(|r| r.episode_rmse.iter().flatten().copied()),
        ),
        episode_coverage95: mean(
            runs.iter()
                .flat_map(|r| r.episode_coverage95.iter().flatten().copied()),
        ),
        effective_dim: mean(runs.iter().filter_map(|r| r.final_effective_dim)),
        physical_params: first.map(|r| r.physical_params).unwrap_or(0),
        median_wall_s: median(runs.iter().map(|r| r.wall_s).collect()),
    }
}

/// The report as a markdown table.
pub fn table(report: &MbrlReport) -> String {
    let mut t = String::from(
        "| preset | model | solved ≤ 3 episodes | episodes to solve (median; per seed) | interaction to solve (s, median) | RMSE, random states | 95 % coverage, random states | RMSE, next episode | 95 % coverage, next episode | d̃ (d_θ) | wall / run (s) |\n|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let f = |v: Option<f64>, p: usize| v.map(|x| format!("{x:.p$}")).unwrap_or_else(|| "–".into());
    for c in &report.cells {
        let per: Vec<String> = c
            .episodes_to_solve
            .iter()
            .map(|k| k.map(|k| k.to_string()).unwrap_or_else(|| "–".into()))
            .collect();
        t.push_str(&format!(
            "| {} | {} | {}/{} | {} ({}) | {} | {} | {} | {} | {} | {} ({}) | {:.1} |\n",
            c.preset,
            c.model,
            c.solved_within_3,
            c.seeds.len(),
            c.median_episodes_to_solve,
            per.join(" "),
            f(c.median_interaction_s, 1),
            f(c.rmse, 4),
            f(c.coverage95, 3),
            f(c.episode_rmse, 4),
            f(c.episode_coverage95, 3),
            f(c.effective_dim, 2),
            c.physical_params,
            c.median_wall_s,
        ));
    }
    t
}
