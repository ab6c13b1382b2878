//! `gprl gp step-function`: appendix B.5 of the GP value-RL thesis — an exact GP, an SVGP and a
//! 4-layer deep GP (one unit per layer, RBF kernels) fitted to a noisy step; figures B.6 / B.7.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use gprl_experiments::step_function::{step_function, StepFunctionConfig, StepFunctionResult};
use gprl_plot::{Chart, Legend, Series};

use crate::output::{write_json, Out};

/// Run the experiment, write `step_function.{png,svg}`, `step_function_layers.{png,svg}` and
/// `step_function.json` into `dir`, and return the result.
pub fn run_experiment(
    dir: &Path,
    seed: u64,
    out: Out,
) -> Result<(StepFunctionResult, Vec<PathBuf>)> {
    let cfg = StepFunctionConfig {
        seed,
        ..StepFunctionConfig::default()
    };
    out.progress(format!(
        "step function (thesis B.5): {} training points, GP / SVGP (M = {}) / {}-layer deep GP, {} Adam steps",
        cfg.n_train, cfg.num_inducing, cfg.dgp_layers, cfg.iters
    ));
    let res = step_function(&cfg)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write_json(&dir.join("step_function.json"), &res)?;
    let mut figures = Vec::new();
    let mut chart = Chart::new(
        "Step function (thesis B.5): predictive mean ± 2σ of f",
        "x",
        "y",
    )
    .with(Series::points(
        "train",
        res.train.x.clone(),
        res.train.y.clone(),
    ))
    .with(Series::points(
        "test",
        res.test.x.clone(),
        res.test.y.clone(),
    ))
    .with(Series::line("truth", res.grid.clone(), res.truth.clone()));
    for m in &res.models {
        let sd: Vec<f64> = m.var.iter().map(|v| v.max(0.0).sqrt()).collect();
        let lo = m.mean.iter().zip(&sd).map(|(a, s)| a - 2.0 * s).collect();
        let hi = m.mean.iter().zip(&sd).map(|(a, s)| a + 2.0 * s).collect();
        let label = format!("{} (test RMSE {:.3})", m.name, m.test_rmse);
        chart = chart.with(Series::line(label, res.grid.clone(), m.mean.clone()).band(lo, hi));
    }
    chart = chart.y_range(-3.0, 3.5).legend(Legend::UpperRight);
    let mut layers = Chart::new(
        "Deep GP per layer (thesis figure B.7): mean ± 2σ",
        "x",
        "layer output",
    );
    for (l, layer) in res.dgp_layers.iter().enumerate() {
        let (m, v) = (&layer.mean, &layer.var);
        let sd: Vec<f64> = v.iter().map(|v| v.max(0.0).sqrt()).collect();
        let lo = m.iter().zip(&sd).map(|(a, s)| a - 2.0 * s).collect();
        let hi = m.iter().zip(&sd).map(|(a, s)| a + 2.0 * s).collect();
        layers = layers.with(
            Series::line(format!("layer {}", l + 1), res.grid.clone(), m.clone()).band(lo, hi),
        );
    }
    for ext in ["png", "svg"] {
        let p = dir.join(format!("step_function.{ext}"));
        chart.save(&p)?;
        figures.push(p);
        let p = dir.join(format!("step_function_layers.{ext}"));
        layers.save(&p)?;
        figures.push(p);
    }
    Ok((res, figures))
}

/// `gprl gp step-function`.
pub fn run(dir: &Path, seed: u64, out: Out) -> Result<()> {
    let (res, figures) = run_experiment(dir, seed, out)?;
    report(&res, &figures, dir, out)
}

/// Print the table and the JSON summary.
pub fn report(res: &StepFunctionResult, figures: &[PathBuf], dir: &Path, out: Out) -> Result<()> {
    out.say(format!(
        "{:<6} {:>11} {:>10} {:>14} {:>8}",
        "model", "train RMSE", "test RMSE", "objective", "fit s"
    ));
    for m in &res.models {
        out.say(format!(
            "{:<6} {:>11.4} {:>10.4} {:>14.3} {:>8.2}",
            m.name, m.train_rmse, m.test_rmse, m.objective, m.fit_seconds
        ));
    }
    out.say(format!("figures and results in {}", dir.display()));
    out.summary(&serde_json::json!({
        "experiment": "step-function",
        "models": res.models.iter().map(|m| serde_json::json!({
            "name": m.name, "train_rmse": m.train_rmse, "test_rmse": m.test_rmse,
            "objective": m.objective, "fit_seconds": m.fit_seconds,
        })).collect::<Vec<_>>(),
        "figures": figures,
        "out": dir,
    }))
}
