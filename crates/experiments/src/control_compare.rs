//! The comparison suites behind `gprl compare --suite blackbox|mpc`: method × function (black
//! box) and method × prior (MPC) tables, with seeds / episodes run in parallel on a private
//! rayon pool (`jobs` threads; each run itself single-threaded).

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{ExpError, Result};
use gprl_control::blackbox::{optimize, OptimizeConfig, TestFunction};
use gprl_control::mpc::{plan, PlanConfig};
use gprl_control::priors::{PriorConfig, PriorKind};
use gprl_control::solver::{Method, MethodConfig};
use gprl_control::ControlError;

fn pool(jobs: usize) -> gprl_control::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| ControlError::InvalidConfig {
            field: "jobs",
            value: jobs.to_string(),
            reason: if e.to_string().is_empty() {
                "thread pool"
            } else {
                "could not build the thread pool"
            },
        })
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// [`ControlError::TooLarge`] when a suite's `bytes` exceed [`gprl_control::MEMORY_LIMIT_BYTES`].
fn too_large(what: impl FnOnce() -> String, bytes: f64) -> Result<()> {
    if bytes.is_finite() && bytes <= gprl_control::MEMORY_LIMIT_BYTES {
        Ok(())
    } else {
        Err(ControlError::TooLarge {
            what: what(),
            bytes,
            limit: gprl_control::MEMORY_LIMIT_BYTES,
        }
        .into())
    }
}

/// Configuration of the black-box suite (defaults: the reference setting).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareBlackboxConfig {
    /// Functions (default: all five).
    pub functions: Vec<TestFunction>,
    /// Methods (default: CEM, iCEM, MPPI, AIS, REPS, LBPS, ESSPS).
    pub methods: Vec<Method>,
    /// Seeds per cell (default 5: seeds `first_seed..first_seed + seeds`).
    pub seeds: usize,
    /// First seed (default 0).
    pub first_seed: u64,
    /// Dimension (default 5).
    pub dim: usize,
    /// Samples K (default 100).
    pub samples: usize,
    /// Iterations (default 50).
    pub iters: usize,
    /// Method hyperparameters applied to every method (`method` field ignored); default: the
    /// reference ones (LBPS δ = 0.5 here).
    pub method_params: Option<MethodConfig>,
    /// Parallel jobs (default 2).
    pub jobs: usize,
}

impl Default for CompareBlackboxConfig {
    fn default() -> Self {
        Self {
            functions: TestFunction::ALL.to_vec(),
            methods: Method::ALL.to_vec(),
            seeds: 5,
            first_seed: 0,
            dim: 5,
            samples: 100,
            iters: 50,
            method_params: None,
            jobs: 2,
        }
    }
}

/// One cell of the black-box table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BlackboxRow {
    /// Function.
    pub function: String,
    /// Method.
    pub method: String,
    /// Median over seeds of the final cost `f(μ) − f*`.
    pub median_final_cost: f64,
    /// Final cost per seed.
    pub final_costs: Vec<f64>,
    /// Median over seeds of the reference code's logged figure: the mean observed cost of the K
    /// samples of the last iteration (`trace["mean"][-1]` in `ppi/algorithms.py`).
    pub median_final_mean_sample_cost: f64,
    /// That figure per seed.
    pub final_mean_sample_costs: Vec<f64>,
    /// Median over seeds of the lowest noise-free cost of any sample evaluated.
    pub median_best_sample_cost: f64,
    /// Median over seeds of the cost of the mean after each iteration (for plots).
    pub median_cost_trace: Vec<f64>,
    /// Median over seeds of the ESS per iteration.
    pub median_ess_trace: Vec<f64>,
    /// Mean wall time per iteration, milliseconds.
    pub ms_per_iter: f64,
}

/// Result of the black-box suite.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CompareBlackboxResult {
    /// The configuration run.
    pub config: CompareBlackboxConfig,
    /// Rows, function-major.
    pub rows: Vec<BlackboxRow>,
}

/// Run the black-box suite.
pub fn compare_blackbox(cfg: &CompareBlackboxConfig) -> Result<CompareBlackboxResult> {
    if cfg.seeds == 0 {
        return Err(ExpError::invalid("seeds", 0, "must be at least 1"));
    }
    // Sizes before allocating: every job's config and result (with its per-iteration traces).
    let runs = (cfg.functions.len() * cfg.methods.len()) as f64 * cfg.seeds as f64;
    let per_run = (std::mem::size_of::<OptimizeConfig>()
        + std::mem::size_of::<gprl_control::blackbox::OptimizeResult>()) as f64
        + 8.0 * 4.0 * cfg.iters as f64;
    too_large(
        || format!("the black-box suite with {} seeds per cell", cfg.seeds),
        runs * per_run,
    )?;
    let mut jobs = Vec::new();
    for &f in &cfg.functions {
        for &m in &cfg.methods {
            for seed in gprl_control::seed_sequence("seeds", cfg.first_seed, cfg.seeds)? {
                let mut c = OptimizeConfig::new(f, m, seed);
                if let Some(p) = &cfg.method_params {
                    c.method = MethodConfig {
                        method: m,
                        ..p.clone()
                    };
                }
                c.dim = cfg.dim;
                c.samples = cfg.samples;
                c.iters = cfg.iters;
                c.validate()?;
                jobs.push(c);
            }
        }
    }
    let results: Vec<Result<(gprl_control::blackbox::OptimizeResult, f64)>> = pool(cfg.jobs)?
        .install(|| {
            jobs.par_iter()
                .map(|c| {
                    let tic = Instant::now();
                    let r = optimize(c)?;
                    Ok((r, tic.elapsed().as_secs_f64() * 1e3 / c.iters as f64))
                })
                .collect()
        });
    let results = results.into_iter().collect::<Result<Vec<_>>>()?;
    let mut rows = Vec::new();
    for cell in results.chunks(cfg.seeds.max(1)) {
        let finals: Vec<f64> = cell.iter().map(|(r, _)| r.final_cost).collect();
        let sample_means: Vec<f64> = cell.iter().map(|(r, _)| r.final_mean_sample_cost).collect();
        let bests: Vec<f64> = cell.iter().map(|(r, _)| r.best_cost).collect();
        let iters = cell[0].0.cost_trace.len();
        let trace = (0..iters)
            .map(|i| {
                median(
                    &cell
                        .iter()
                        .map(|(r, _)| r.cost_trace[i])
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        let ess = (0..iters)
            .map(|i| median(&cell.iter().map(|(r, _)| r.trace[i].ess).collect::<Vec<_>>()))
            .collect();
        rows.push(BlackboxRow {
            function: cell[0].0.function.clone(),
            method: cell[0].0.method.clone(),
            median_final_cost: median(&finals),
            final_costs: finals,
            median_final_mean_sample_cost: median(&sample_means),
            final_mean_sample_costs: sample_means,
            median_best_sample_cost: median(&bests),
            median_cost_trace: trace,
            median_ess_trace: ess,
            ms_per_iter: cell.iter().map(|(_, t)| t).sum::<f64>() / cell.len() as f64,
        });
    }
    Ok(CompareBlackboxResult {
        config: cfg.clone(),
        rows,
    })
}

/// Configuration of the MPC suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareMpcConfig {
    /// Environment (default `Pendulum-v1`).
    pub env: String,
    /// Methods (default MPPI, CEM, iCEM, LBPS).
    pub methods: Vec<Method>,
    /// Priors (default independent, coloured, gp-se, gp-matern32).
    pub priors: Vec<PriorKind>,
    /// Samples K (default 64).
    pub samples: usize,
    /// Horizon H (default 30).
    pub horizon: usize,
    /// Episodes per cell (default 10, seeds `seed..seed + episodes`).
    pub episodes: usize,
    /// First seed (default 0).
    pub seed: u64,
    /// Prior template (lengthscale etc.; `kind` ignored). Default: [`PriorConfig::default`].
    pub prior_params: PriorConfig,
    /// Method template (`method` ignored). Default: [`MethodConfig::new`] with LBPS δ = 0.5
    /// (the reference black-box value; with the MPC default δ = 0.9 LBPS + GP-SE returns −155.0
    /// on Pendulum-v1 seeds 0–9 instead of −144.1, pytorch-mppi −149.0).
    pub method_params: Option<MethodConfig>,
    /// Episode length cap.
    pub max_steps: Option<usize>,
    /// Warm-start iterations (default 50).
    pub warmstart_iters: usize,
    /// Initial states per episode (e.g. from the pytorch-mppi fixture).
    pub initial_states: Option<Vec<Vec<f64>>>,
    /// Parallel jobs (default 1, so that the time per planning step is uncontended).
    pub jobs: usize,
    /// Rollout threads inside each run (default 1).
    pub threads: usize,
}

impl Default for CompareMpcConfig {
    fn default() -> Self {
        Self {
            env: "Pendulum-v1".into(),
            methods: vec![Method::Mppi, Method::Cem, Method::Icem, Method::Lbps],
            priors: vec![
                PriorKind::Independent,
                PriorKind::Coloured,
                PriorKind::GpSe,
                PriorKind::GpMatern32,
            ],
            samples: 64,
            horizon: 30,
            episodes: 10,
            seed: 0,
            prior_params: PriorConfig::default(),
            method_params: Some(MethodConfig {
                lbps_delta: 0.5,
                ..MethodConfig::new(Method::Lbps)
            }),
            max_steps: None,
            warmstart_iters: 50,
            initial_states: None,
            jobs: 1,
            threads: 1,
        }
    }
}

/// One cell of the MPC table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MpcRow {
    /// Method.
    pub method: String,
    /// Prior.
    pub prior: String,
    /// Mean return over episodes.
    pub mean_return: f64,
    /// Standard deviation of the return.
    pub std_return: f64,
    /// Mean smoothness Sm.
    pub mean_smoothness: f64,
    /// Mean power.
    pub mean_power: f64,
    /// Mean time per planning step, milliseconds.
    pub mean_step_ms: f64,
    /// Return per episode.
    pub returns: Vec<f64>,
    /// Executed actions of the first episode (for the action-sequence plot), `[T][d]`.
    pub actions_first_episode: Vec<Vec<f64>>,
}

/// Result of the MPC suite.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CompareMpcResult {
    /// The configuration run.
    pub config: CompareMpcConfig,
    /// Seconds per env step (for plotting actions against time).
    pub dt: f64,
    /// Rows, method-major.
    pub rows: Vec<MpcRow>,
}

/// Run the MPC suite.
pub fn compare_mpc(cfg: &CompareMpcConfig) -> Result<CompareMpcResult> {
    if cfg.episodes == 0 {
        return Err(ExpError::invalid("episodes", 0, "must be at least 1"));
    }
    if cfg.methods.is_empty() || cfg.priors.is_empty() {
        return Err(ExpError::invalid(
            "methods / priors",
            "[]",
            "need at least one of each",
        ));
    }
    // Sizes before allocating: every job's config and result (actions and logs per step).
    let runs = (cfg.methods.len() * cfg.priors.len()) as f64 * cfg.episodes as f64;
    let per_run = (std::mem::size_of::<PlanConfig>()
        + std::mem::size_of::<gprl_control::mpc::PlanResult>()) as f64
        + 8.0 * 8.0 * cfg.max_steps.unwrap_or(1000) as f64;
    too_large(
        || format!("the MPC suite with {} episodes per cell", cfg.episodes),
        runs * per_run,
    )?;
    let mut jobs = Vec::new();
    for &m in &cfg.methods {
        for &p in &cfg.priors {
            let seeds = gprl_control::seed_sequence("episodes", cfg.seed, cfg.episodes)?;
            for (e, seed) in seeds.enumerate() {
                let mut c = PlanConfig::new(&cfg.env, m, p);
                if let Some(mp) = &cfg.method_params {
                    c.method = MethodConfig {
                        method: m,
                        ..mp.clone()
                    };
                }
                c.prior = PriorConfig {
                    kind: p,
                    ..cfg.prior_params.clone()
                };
                c.samples = cfg.samples;
                c.horizon = cfg.horizon;
                c.episodes = 1;
                c.seed = seed;
                c.max_steps = cfg.max_steps;
                c.warmstart_iters = cfg.warmstart_iters;
                c.threads = cfg.threads;
                c.initial_states = cfg
                    .initial_states
                    .as_ref()
                    .map(|s| vec![s.get(e).cloned().unwrap_or_default()]);
                c.validate()?;
                jobs.push(c);
            }
        }
    }
    let results: Vec<gprl_control::Result<gprl_control::mpc::PlanResult>> =
        pool(cfg.jobs)?.install(|| jobs.par_iter().map(plan).collect());
    let results = results
        .into_iter()
        .collect::<gprl_control::Result<Vec<_>>>()?;
    let dt = results.first().map(|r| r.dt).unwrap_or(0.0);
    let mut rows = Vec::new();
    for cell in results.chunks(cfg.episodes.max(1)) {
        let eps: Vec<&gprl_control::mpc::EpisodeResult> =
            cell.iter().flat_map(|r| r.episodes.iter()).collect();
        let n = eps.len() as f64;
        let returns: Vec<f64> = eps.iter().map(|e| e.episode_return).collect();
        let mean = returns.iter().sum::<f64>() / n;
        rows.push(MpcRow {
            method: cell[0].method.clone(),
            prior: cell[0].prior.clone(),
            mean_return: mean,
            std_return: (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt(),
            mean_smoothness: eps.iter().map(|e| e.smoothness).sum::<f64>() / n,
            mean_power: eps.iter().map(|e| e.power).sum::<f64>() / n,
            mean_step_ms: eps.iter().map(|e| e.step_ms).sum::<f64>() / n,
            returns,
            actions_first_episode: eps[0].actions.clone(),
        });
    }
    Ok(CompareMpcResult {
        config: cfg.clone(),
        dt,
        rows,
    })
}
