//! `gprl optimize` (black-box) and `gprl plan` (MPC): Monte Carlo posterior policy iteration
//! with GP action priors, and the `blackbox` / `mpc` comparison suites.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use gprl_control::blackbox::{optimize, OptimizeConfig, TestFunction};
use gprl_control::mpc::{plan, time_shift_figure, PlanConfig, TimeShiftConfig};
use gprl_control::priors::{PriorConfig, PriorKind};
use gprl_control::Method;
use gprl_experiments::control_compare::{
    compare_blackbox, compare_mpc, CompareBlackboxConfig, CompareMpcConfig,
};
use gprl_plot::{Chart, Series};

use crate::output::{
    check_extension, check_writable, refuse_existing_file, write_json, write_new_dir,
    write_new_file, Out,
};

/// `gprl optimize`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct OptimizeArgs {
    /// Test function: himmelblau, rosenbrock, rastrigin, styblinski-tang, noisy-sphere.
    #[arg(long)]
    pub function: TestFunction,
    /// Dimension.
    #[arg(long, default_value_t = 5)]
    pub dim: usize,
    /// Method: cem, icem, mppi, ais, reps, lbps, essps.
    #[arg(long, default_value = "lbps")]
    pub method: Method,
    /// Samples per iteration K.
    #[arg(long, default_value_t = 100)]
    pub samples: usize,
    /// Iterations.
    #[arg(long, default_value_t = 50)]
    pub iters: usize,
    /// Elites (CEM, iCEM; ESSPS's target ESS).
    #[arg(long)]
    pub elites: Option<usize>,
    /// Seeds to run (seed, seed+1, ...); the summary reports each and the median.
    #[arg(long, default_value_t = 1)]
    pub seeds: usize,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `gprl plan`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct PlanArgs {
    /// Environment (continuous actions): Pendulum-v1, MountainCarContinuous-v0,
    /// LunarLanderContinuous-v3, CartPoleSwingUp-v0, QubeSwingUp-v0.
    #[arg(long, default_value = "Pendulum-v1")]
    pub env: String,
    /// Method: cem, icem, mppi, ais, reps, lbps, essps.
    #[arg(long, default_value = "lbps")]
    pub method: Method,
    /// Prior: independent, coloured, gp-se, gp-matern12, gp-matern32, gp-matern52, gp-periodic.
    #[arg(long, default_value = "gp-se")]
    pub prior: PriorKind,
    /// GP prior lengthscale in seconds.
    #[arg(long, default_value_t = 1.0)]
    pub lengthscale: f64,
    /// Samples per iteration K.
    #[arg(long, default_value_t = 64)]
    pub samples: usize,
    /// Planning horizon H (steps).
    #[arg(long, default_value_t = 30)]
    pub horizon: usize,
    /// Episodes (seeds seed, seed+1, ...).
    #[arg(long, default_value_t = 1)]
    pub episodes: usize,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Cap on the episode length (default: the env's time limit).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Threads for the rollouts.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Write the first episode as an animated GIF.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Write the executed actions of every episode as a plot (PNG or SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Run `gprl optimize`.
pub fn run_optimize(a: OptimizeArgs, out: Out) -> Result<()> {
    if a.seeds == 0 {
        anyhow::bail!("--seeds must be at least 1");
    }
    let seeds =
        gprl_control::seed_sequence("--seeds (seeds --seed, --seed + 1, …)", a.seed, a.seeds)?;
    let mut results = Vec::new();
    for seed in seeds {
        let mut cfg = OptimizeConfig::new(a.function, a.method, seed);
        cfg.dim = a.dim;
        cfg.samples = a.samples;
        cfg.iters = a.iters;
        if let Some(e) = a.elites {
            cfg.method.elites = e;
        }
        let r = optimize(&cfg)?;
        out.say(format!(
            "{} d={} {} seed {}: final cost {:.6} (best sample {:.6})",
            r.function, r.dim, r.method, r.seed, r.final_cost, r.best_cost
        ));
        results.push(r);
    }
    let mut finals: Vec<f64> = results.iter().map(|r| r.final_cost).collect();
    finals.sort_by(f64::total_cmp);
    let median = median_sorted(&finals);
    if results.len() > 1 {
        out.say(format!(
            "median final cost over {} seeds: {median:.6}",
            results.len()
        ));
    }
    out.summary(&serde_json::json!({
        "function": results[0].function,
        "method": results[0].method,
        "dim": a.dim,
        "final_cost": median,
        "per_seed": results.iter().map(|r| serde_json::json!({
            "seed": r.seed, "final_cost": r.final_cost, "best_cost": r.best_cost, "final_mean": r.final_mean,
        })).collect::<Vec<_>>(),
    }))
}

/// Run `gprl plan`.
pub fn run_plan(a: PlanArgs, out: Out) -> Result<()> {
    let mut cfg = PlanConfig::new(&a.env, a.method, a.prior);
    cfg.prior = PriorConfig {
        lengthscale: a.lengthscale,
        ..PriorConfig::of(a.prior)
    };
    cfg.samples = a.samples;
    cfg.horizon = a.horizon;
    cfg.episodes = a.episodes;
    cfg.seed = a.seed;
    cfg.max_steps = a.max_steps;
    cfg.threads = a.threads;
    cfg.render = a.render.is_some();
    cfg.validate()?;
    // Output paths are checked before the run, not after it.
    if let Some(p) = &a.render {
        check_extension(p, "--render", &["gif"])?;
        refuse_existing_file(p, "--render")?;
        check_writable(p, "--render")?;
    }
    if let Some(p) = &a.plot {
        check_extension(p, "--plot", &["png", "svg"])?;
        refuse_existing_file(p, "--plot")?;
        check_writable(p, "--plot")?;
    }
    out.progress(format!(
        "MPC on {} with {} and a {} prior (K = {}, H = {}), {} episode(s)",
        a.env,
        a.method.name(),
        a.prior.name(),
        a.samples,
        a.horizon,
        a.episodes
    ));
    let res = plan(&cfg)?;
    for e in &res.episodes {
        out.say(format!(
            "seed {}: return {:.2} in {} steps, Sm {:.4}, power {:.4}, {:.3} ms per planning step",
            e.seed, e.episode_return, e.length, e.smoothness, e.power, e.step_ms
        ));
    }
    out.say(format!(
        "mean return {:.2} ± {:.2}, Sm {:.4}, power {:.4}, {:.3} ms per planning step",
        res.mean_return, res.std_return, res.mean_smoothness, res.mean_power, res.mean_step_ms
    ));
    if let Some(path) = &a.render {
        let frames = &res.episodes[0].frames;
        write_new_file(path, "--render", |tmp| {
            gprl_envs::render::write_gif(tmp, frames, 1.0 / res.dt)
                .with_context(|| format!("writing {}", path.display()))
        })?;
        out.say(format!(
            "wrote {} ({} frames)",
            path.display(),
            frames.len()
        ));
    }
    if let Some(path) = &a.plot {
        let mut chart = Chart::new(
            format!(
                "{}: executed actions ({}, {})",
                res.env, res.method, res.prior
            ),
            "time [s]",
            "action",
        );
        for e in &res.episodes {
            let t: Vec<f64> = (0..e.actions.len()).map(|i| i as f64 * res.dt).collect();
            let dims = e.actions.first().map_or(0, Vec::len);
            for j in 0..dims {
                let y = e.actions.iter().map(|r| r[j]).collect();
                chart = chart.with(Series::line(
                    format!("seed {} a[{j}]", e.seed),
                    t.clone(),
                    y,
                ));
            }
        }
        write_new_file(path, "--plot", |tmp| Ok(chart.save(tmp)?))?;
        out.say(format!("wrote {}", path.display()));
    }
    out.summary(&serde_json::json!({
        "env": res.env, "method": res.method, "prior": res.prior, "lengthscale": res.lengthscale,
        "samples": res.samples, "horizon": res.horizon,
        "mean_return": res.mean_return, "std_return": res.std_return,
        "mean_smoothness": res.mean_smoothness, "mean_power": res.mean_power, "mean_step_ms": res.mean_step_ms,
        "per_seed": res.episodes.iter().map(|e| serde_json::json!({
            "seed": e.seed, "return": e.episode_return, "length": e.length,
            "smoothness": e.smoothness, "power": e.power, "step_ms": e.step_ms,
        })).collect::<Vec<_>>(),
    }))
}

fn median_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// `gprl compare --suite blackbox`: method × function table of median final costs, cost curves.
pub fn compare_blackbox_suite(seeds: usize, dir: &Path, out: Out) -> Result<()> {
    let cfg = CompareBlackboxConfig {
        seeds,
        ..CompareBlackboxConfig::default()
    };
    out.progress(format!(
        "black-box suite: {} functions x {} methods x {} seeds (d = {}, K = {}, {} iterations)",
        cfg.functions.len(),
        cfg.methods.len(),
        cfg.seeds,
        cfg.dim,
        cfg.samples,
        cfg.iters
    ));
    let t0 = std::time::Instant::now();
    let res = compare_blackbox(&cfg)?;
    let wall = t0.elapsed().as_secs_f64();
    let mut md = String::from(
        "Cells: median over seeds. f(μ) − f*: the final mean's cost; last-iteration sample mean: \
         the reference code's logged figure (`trace[\"mean\"][-1]`, the mean observed cost of the \
         last iteration's K samples).\n\n\
         | function | method | median f(μ) − f* | median last-iteration sample mean | per seed (f(μ) − f*) | ms / iteration |\n|---|---|---:|---:|---|---:|\n",
    );
    for r in &res.rows {
        md += &format!(
            "| {} | {} | {:.4} | {:.4} | {} | {:.3} |\n",
            r.function,
            r.method,
            r.median_final_cost,
            r.median_final_mean_sample_cost,
            r.final_costs
                .iter()
                .map(|c| format!("{c:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            r.ms_per_iter
        );
    }
    let figures = write_new_dir(dir, "--out", |tmp| {
        write_json(&tmp.join("blackbox.json"), &res)?;
        std::fs::write(tmp.join("blackbox.md"), &md)?;
        blackbox_figures(&cfg, &res, tmp)
    })?;
    out.say(md.trim_end());
    out.say(format!("wrote {} ({wall:.1} s)", dir.display()));
    out.summary(&serde_json::json!({
        "suite": "blackbox", "wall_s": wall, "out": dir, "figures": figures,
        "rows": res.rows.iter().map(|r| serde_json::json!({
            "function": r.function, "method": r.method, "median_final_cost": r.median_final_cost,
            "final_costs": r.final_costs, "ms_per_iter": r.ms_per_iter,
            "median_final_mean_sample_cost": r.median_final_mean_sample_cost,
        })).collect::<Vec<_>>(),
    }))
}

/// The cost-curve figures of the black-box suite (one per function, PNG and SVG) in `dir`.
fn blackbox_figures(
    cfg: &CompareBlackboxConfig,
    res: &gprl_experiments::control_compare::CompareBlackboxResult,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut figures = Vec::new();
    for f in &cfg.functions {
        let name = f.name();
        let mut chart = Chart::new(
            format!("{name} (d = {}): median cost of the mean", cfg.dim),
            "iteration",
            "log10 cost",
        );
        for r in res.rows.iter().filter(|r| r.function == name) {
            let x = (1..=r.median_cost_trace.len()).map(|i| i as f64).collect();
            let y = r
                .median_cost_trace
                .iter()
                .map(|c| c.max(1e-12).log10())
                .collect();
            chart = chart.with(Series::line(r.method.clone(), x, y));
        }
        for ext in ["png", "svg"] {
            let p = dir.join(format!("blackbox_{name}.{ext}"));
            chart.save(&p)?;
            figures.push(p);
        }
    }
    Ok(figures)
}

/// `gprl compare --suite mpc`: method × prior table (return, Sm, power, time per planning step).
pub fn compare_mpc_suite(env: &str, episodes: usize, dir: &Path, out: Out) -> Result<()> {
    let cfg = CompareMpcConfig {
        env: env.to_string(),
        episodes,
        jobs: 2,
        ..CompareMpcConfig::default()
    };
    out.progress(format!(
        "MPC suite on {}: {} methods x {} priors x {} episodes (K = {}, H = {})",
        cfg.env,
        cfg.methods.len(),
        cfg.priors.len(),
        cfg.episodes,
        cfg.samples,
        cfg.horizon
    ));
    let t0 = std::time::Instant::now();
    let res = compare_mpc(&cfg)?;
    let wall = t0.elapsed().as_secs_f64();
    let mut md = String::from("| method | prior | return (mean ± sd) | Sm | power | ms / planning step |\n|---|---|---:|---:|---:|---:|\n");
    for r in &res.rows {
        md += &format!(
            "| {} | {} | {:.1} ± {:.1} | {:.4} | {:.4} | {:.3} |\n",
            r.method,
            r.prior,
            r.mean_return,
            r.std_return,
            r.mean_smoothness,
            r.mean_power,
            r.mean_step_ms
        );
    }
    let mut chart = Chart::new(
        format!("{}: executed actions, first episode", cfg.env),
        "time [s]",
        "a[0]",
    );
    for r in &res.rows {
        let t = (0..r.actions_first_episode.len())
            .map(|i| i as f64 * res.dt)
            .collect();
        let y = r
            .actions_first_episode
            .iter()
            .map(|a| a.first().copied().unwrap_or(f64::NAN))
            .collect();
        chart = chart.with(Series::line(format!("{} / {}", r.method, r.prior), t, y));
    }
    let shift = time_shift_chart()?;
    let figures = write_new_dir(dir, "--out", |tmp| {
        write_json(&tmp.join("mpc.json"), &res)?;
        std::fs::write(tmp.join("mpc.md"), &md)?;
        let mut figures = Vec::new();
        for ext in ["png", "svg"] {
            let p = tmp.join(format!("mpc_actions.{ext}"));
            chart.save(&p)?;
            figures.push(p);
            let p = tmp.join(format!("time_shift.{ext}"));
            shift.save(&p)?;
            figures.push(p);
        }
        Ok(figures)
    })?;
    out.say(md.trim_end());
    out.say(format!("wrote {} ({wall:.1} s)", dir.display()));
    out.summary(&serde_json::json!({
        "suite": "mpc", "env": cfg.env, "wall_s": wall, "out": dir, "figures": figures,
        "rows": res.rows.iter().map(|r| serde_json::json!({
            "method": r.method, "prior": r.prior, "mean_return": r.mean_return, "std_return": r.std_return,
            "mean_smoothness": r.mean_smoothness, "mean_power": r.mean_power, "mean_step_ms": r.mean_step_ms,
        })).collect::<Vec<_>>(),
    }))
}

/// The GP time shift of the appendix: a posterior over one planning window and its shift to the
/// next window (conditioning the time-extended prior on the old solution), mean ± 2σ.
fn time_shift_chart() -> Result<Chart> {
    let cfg = TimeShiftConfig::default();
    let f = time_shift_figure(&cfg)?;
    let band = |m: &[f64], s: &[f64]| -> (Vec<f64>, Vec<f64>) {
        (
            m.iter().zip(s).map(|(a, b)| a - 2.0 * b).collect(),
            m.iter().zip(s).map(|(a, b)| a + 2.0 * b).collect(),
        )
    };
    let (lo_o, hi_o) = band(&f.mean_old, &f.std_old);
    let (lo_n, hi_n) = band(&f.mean_new, &f.std_new);
    Ok(Chart::new(
        format!(
            "GP time shift by {} steps: old window vs shifted prior (mean ± 2σ)",
            cfg.shift_steps
        ),
        "time [s]",
        "action",
    )
    .with(Series::line("old posterior", f.t_old.clone(), f.mean_old.clone()).band(lo_o, hi_o))
    .with(Series::line("shifted prior", f.t_new.clone(), f.mean_new.clone()).band(lo_n, hi_n))
    .with(Series::points(
        "pseudo-observations",
        f.t_obs.clone(),
        f.y_obs.clone(),
    )))
}
