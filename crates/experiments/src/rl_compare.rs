//! `compare(suite, seeds)`: every agent of the thesis on one environment, seeds in parallel
//! (rayon), and the data of Tables 4.1-4.4, the stability count of section 4.4 and the curves of
//! figures 4.1 / 4.2, B.4 and B.5.
//!
//! Statistics: returns are pooled over seeds (mean ± sd with ddof 0, max); "Sig. BTR" is the
//! one-tailed rank-sum test of the pooled evaluation returns against the random agent's pooled
//! evaluation returns (p < 0.05); the stability count is the number of seeds whose own
//! evaluation returns are significantly better than random's. Peak memory is the process's
//! VmHWM (shared by parallel runs: an upper bound per run). Energy is the CPU packages' RAPL counter
//! over the run (training and evaluation; [`crate::energy`]), likewise shared by parallel runs,
//! and 'n/a' where the machine does not expose it.

use crate::config::{AgentConfig, RunConfig};
use crate::error::{ExpError, Result};
use crate::presets::preset_config;
use crate::results::{train_and_eval_interruptible, RunSummary};
use gprl_rl::runner::TrainOutcome;
use gprl_rl::stats::{mann_whitney_greater, mean_std, Method};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which environment's table to reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Suite {
    /// CartPole-v1: GP-Q (SVGP), GP-Q (DGP), DQN (MLP), DQN (linear), random (Tables 4.1, 4.2),
    /// plus gprl's GP-Q (SVGP) with refit targets.
    Cartpole,
    /// LunarLander-v3: the above plus GP-SARSA (DGP) (Tables 4.3, 4.4).
    Lunarlander,
    /// Pendulum-v1 (continuous actions): SAC (RL-Zoo preset) and random.
    Pendulum,
    /// MountainCarContinuous-v0: SAC with gSDE (RL-Zoo preset) and random.
    Mountaincarcontinuous,
    /// LunarLanderContinuous-v3: SAC (RL-Zoo preset) and random.
    Lunarlandercontinuous,
}

impl std::str::FromStr for Suite {
    type Err = ExpError;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "cartpole" => Ok(Suite::Cartpole),
            "lunarlander" | "lunar" => Ok(Suite::Lunarlander),
            "pendulum" => Ok(Suite::Pendulum),
            "mountaincarcontinuous" => Ok(Suite::Mountaincarcontinuous),
            "lunarlandercontinuous" => Ok(Suite::Lunarlandercontinuous),
            _ => Err(ExpError::invalid(
                "suite",
                s,
                "must be cartpole, lunarlander, pendulum, mountaincarcontinuous or \
                 lunarlandercontinuous",
            )),
        }
    }
}

impl Suite {
    /// The presets of the suite: every agent of the thesis tables, the GP agents in gprl's
    /// configuration (refit targets: the thesis' fixed targets collapse, docs/results.md); the
    /// thesis configurations stay available by name (`--presets cartpole-gpq-svgp,...`).
    pub fn presets(&self) -> Vec<&'static str> {
        match self {
            Suite::Cartpole => {
                vec![
                    "cartpole-dqn-mlp",
                    "cartpole-gpq-dgp-refit",
                    "cartpole-gpq-svgp-refit",
                    "cartpole-random",
                    "cartpole-dqn-linear",
                ]
            }
            Suite::Lunarlander => vec![
                "lunarlander-dqn-mlp",
                "lunarlander-gpq-dgp-refit",
                "lunarlander-gpsarsa-dgp-refit",
                "lunarlander-gpq-svgp-refit",
                "lunarlander-random",
                "lunarlander-dqn-linear",
            ],
            Suite::Pendulum => vec!["pendulum-sac", "pendulum-random"],
            Suite::Mountaincarcontinuous => {
                vec!["mountaincarcontinuous-sac", "mountaincarcontinuous-random"]
            }
            Suite::Lunarlandercontinuous => {
                vec!["lunarlandercontinuous-sac", "lunarlandercontinuous-random"]
            }
        }
    }
    /// Evaluation mean at which a run counts as solved (CartPole 475, Lunar Lander and its
    /// continuous version 200, MountainCarContinuous 90: Gymnasium's `reward_threshold`s;
    /// Pendulum, which has none, −200: gprl's choice, a swing-up held upright in every episode,
    /// below the zoo's −157).
    pub fn solved_threshold(&self) -> f64 {
        match self {
            Suite::Cartpole => 475.0,
            Suite::Lunarlander | Suite::Lunarlandercontinuous => 200.0,
            Suite::Pendulum => -200.0,
            Suite::Mountaincarcontinuous => 90.0,
        }
    }
}

/// Options of [`compare`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CompareOptions {
    /// The suite.
    pub suite: Suite,
    /// Seeds 0..seeds (issue: CartPole 10, Lunar Lander 7).
    pub seeds: u64,
    /// Override the presets' training episodes (e.g. a quick look); `None` = thesis budgets.
    pub episodes: Option<u64>,
    /// Override evaluation episodes (default 30).
    pub eval_episodes: Option<usize>,
    /// Only these presets (must belong to the suite's environment); `None` = the whole suite.
    pub presets: Option<Vec<String>>,
    /// Worker threads (`None` = rayon's default, one per core).
    pub threads: Option<usize>,
    /// Add a solve check (every N training episodes, 10 evaluation episodes at the suite's
    /// threshold) to measure the wall time to solve; `None` = no check.
    pub solve_check_every: Option<u64>,
    /// With a solve check: stop training (and evaluate) once it passes. Measured on CartPole this
    /// keeps the solved policy (DQN seeds 0-2: evaluation 490 / 500 / 485 instead of 453 / 207 /
    /// 113 after the full 5e4 steps).
    #[serde(default)]
    pub stop_when_solved: bool,
    /// With a solve check: check for the whole run and evaluate the best checked policy
    /// ([`crate::config::SolveCheck::keep_best`], SB3 `EvalCallback`'s best model).
    #[serde(default)]
    pub keep_best: bool,
    /// Episodes per solve check (`None` = 10).
    #[serde(default)]
    pub solve_check_episodes: Option<usize>,
}

impl CompareOptions {
    /// The whole suite with `seeds` seeds at the thesis budgets.
    pub fn new(suite: Suite, seeds: u64) -> Self {
        Self {
            suite,
            seeds,
            episodes: None,
            eval_episodes: None,
            presets: None,
            threads: None,
            solve_check_every: None,
            stop_when_solved: false,
            keep_best: false,
            solve_check_episodes: None,
        }
    }
}

/// One (preset, seed) run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunResult {
    /// Preset name.
    pub preset: String,
    /// Agent label.
    pub agent: String,
    /// Seed.
    pub seed: u64,
    /// Every training episode's return (reward curve, figures 4.1 / 4.2).
    pub train_returns: Vec<f64>,
    /// Every evaluation episode's return.
    pub eval_returns: Vec<f64>,
    /// Training wall seconds.
    pub train_wall_s: f64,
    /// Evaluation wall seconds.
    pub eval_wall_s: f64,
    /// Training env steps.
    pub train_steps: u64,
    /// Process peak memory (MiB) when the run ended.
    pub peak_mem_mib: Option<f64>,
    /// (env step, negative ELBO per datum) of every GP refit (figure B.4); empty for others.
    pub neg_elbo: Vec<(u64, f64)>,
    /// Per-action Q posterior (mean, variance) at the evaluation start state (figure B.5).
    pub q_at_start: Option<Vec<(f64, f64)>>,
    /// Training wall seconds until the solve check passed.
    pub time_to_solve_s: Option<f64>,
    /// Package energy (kJ) over the run (training and evaluation), where RAPL is exposed.
    #[serde(default)]
    pub energy_kj: Option<f64>,
    /// Training env steps until the solve check passed.
    #[serde(default)]
    pub steps_to_solve: Option<u64>,
    /// The solve check with the best mean return.
    #[serde(default)]
    pub best_check: Option<gprl_rl::runner::CheckRecord>,
    /// The evaluation is of the best check's policy (`--keep-best`).
    #[serde(default)]
    pub kept_best: bool,
}

/// One line of Tables 4.1-4.4.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CompareRow {
    /// Agent label.
    pub agent: String,
    /// Preset.
    pub preset: String,
    /// Seeds run.
    pub seeds: usize,
    /// Training return mean over all episodes of all seeds.
    pub train_mean: f64,
    /// Its standard deviation.
    pub train_std: f64,
    /// Best training return.
    pub train_max: f64,
    /// Evaluation return mean (pooled).
    pub eval_mean: f64,
    /// Its standard deviation.
    pub eval_std: f64,
    /// Best evaluation return.
    pub eval_max: f64,
    /// One-tailed rank-sum p-value vs random (pooled evaluation returns); `None` for random.
    pub p_value: Option<f64>,
    /// p < 0.05.
    pub sig_btr: Option<bool>,
    /// Seeds significantly better than random (section 4.4).
    pub stable_runs: usize,
    /// Seeds whose evaluation mean reaches the suite's threshold.
    pub solved_runs: usize,
    /// Evaluation mean of each seed.
    pub eval_mean_per_seed: Vec<f64>,
    /// Mean training wall seconds per run.
    pub train_wall_s: f64,
    /// Mean evaluation wall seconds per run.
    pub eval_wall_s: f64,
    /// Mean training wall seconds per env step.
    pub wall_s_per_step: f64,
    /// Largest process peak memory seen (MiB).
    pub peak_mem_mib: Option<f64>,
    /// Mean package energy per run (kJ, training and evaluation); `None` where not exposed.
    pub energy_kj: Option<f64>,
    /// Mean wall time to solve over the seeds that solved.
    pub time_to_solve_s: Option<f64>,
    /// Mean training env steps to solve over the seeds that solved.
    #[serde(default)]
    pub steps_to_solve: Option<f64>,
}

/// What `gprl compare` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CompareReport {
    /// Suite.
    pub suite: Suite,
    /// Seeds per agent.
    pub seeds: u64,
    /// CPU model and core count (from /proc/cpuinfo).
    pub machine: String,
    /// Table rows, in the thesis' order.
    pub rows: Vec<CompareRow>,
    /// Every run (curves for the plots).
    pub runs: Vec<RunResult>,
    /// Set when the suite was stopped early ([`compare_interruptible`]): the rows and runs are
    /// those of the runs that had finished. `None` for a complete suite (and for a merge).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interrupted: Option<Interruption>,
}

/// How a suite that was stopped early ended: every run counts in exactly one field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Interruption {
    /// Runs that had finished (training and evaluation); they are in the report.
    pub finished: usize,
    /// Runs in flight when the stop came: stopped at their next env step and left out.
    pub abandoned: usize,
    /// Runs that had not started.
    pub not_started: usize,
}

/// CPU model and logical core count, e.g. `"Intel(R) Xeon(R) Processor, 2 cores"`.
pub fn machine_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{model}, {cores} cores")
}

/// One run of the suite; `None` when `stop` cut it short (an unfinished run is left out).
fn run_one(cfg: &RunConfig, preset: &str, stop: &AtomicBool) -> Result<Option<RunResult>> {
    let meter = crate::energy::EnergyMeter::start();
    let (summary, outcome) = train_and_eval_interruptible(cfg, None, &mut [], stop)?;
    if summary.interrupted.is_some() {
        return Ok(None);
    }
    let energy_kj = meter.and_then(|m| m.kj_since_start());
    Ok(Some(run_result(preset, &summary, &outcome, energy_kj)))
}

/// The report's record of one finished run of `preset` (a row label: a preset name, or a sweep's
/// variant of one): what `compare` and a sweep's report (`crate::sweep`) both tabulate.
pub fn run_result(
    preset: &str,
    summary: &RunSummary,
    outcome: &TrainOutcome,
    energy_kj: Option<f64>,
) -> RunResult {
    let eval = summary.eval.as_ref();
    RunResult {
        preset: preset.to_string(),
        agent: summary.agent.clone(),
        seed: summary.seed,
        train_returns: outcome.episodes.iter().map(|e| e.episode_return).collect(),
        eval_returns: eval.map(|e| e.returns.clone()).unwrap_or_default(),
        train_wall_s: summary.train_wall_s,
        eval_wall_s: eval.map(|e| e.wall_s).unwrap_or(0.0),
        train_steps: summary.train_steps,
        peak_mem_mib: summary.peak_mem_mib,
        neg_elbo: outcome
            .updates
            .iter()
            .filter_map(|u| u.metrics.get("neg_elbo").map(|v| (u.step, v)))
            .collect(),
        q_at_start: summary.q_at_start.clone(),
        time_to_solve_s: summary.time_to_solve_s,
        steps_to_solve: summary.steps_to_solve,
        energy_kj,
        best_check: summary.best_check.clone(),
        kept_best: summary.kept_best,
    }
}

/// The report over `runs` — rows in the order of `labels` (the runs' `preset` field), the
/// tables' statistics ([`table_rows`]) at the suite's solve threshold, this machine — the one
/// place `compare` and a sweep (`crate::sweep`) make their report.
pub fn build_report(
    suite: Suite,
    seeds: u64,
    labels: &[String],
    runs: Vec<RunResult>,
    interrupted: Option<Interruption>,
) -> CompareReport {
    let rows = table_rows(labels, &runs, suite.solved_threshold());
    CompareReport {
        suite,
        seeds,
        machine: machine_description(),
        rows,
        runs,
        interrupted,
    }
}

/// What became of one job of an interruptible suite.
enum JobEnd {
    Finished(Box<RunResult>),
    Abandoned,
    NotStarted,
}

/// Run the suite; `progress` is called (from worker threads) after each run.
/// [`compare_interruptible`] with a stop flag that is never set.
pub fn compare(
    opts: &CompareOptions,
    progress: &(dyn Fn(&RunResult) + Sync),
) -> Result<CompareReport> {
    compare_interruptible(opts, progress, &AtomicBool::new(false))
}

/// [`compare`] that stops early once `stop` is set (by a signal handler, another thread): the
/// runs in flight stop at their next env step and are left out ([`RunSummary::interrupted`](
/// crate::results::RunSummary::interrupted)), the runs not yet started are skipped, and the
/// report holds the finished runs, with [`CompareReport::interrupted`] counting each kind.
pub fn compare_interruptible(
    opts: &CompareOptions,
    progress: &(dyn Fn(&RunResult) + Sync),
    stop: &AtomicBool,
) -> Result<CompareReport> {
    if opts.seeds == 0 {
        return Err(ExpError::invalid("seeds", 0, "must be >= 1"));
    }
    if opts.threads == Some(0) {
        return Err(ExpError::invalid("threads", 0, "must be >= 1"));
    }
    if opts.eval_episodes == Some(0) {
        return Err(ExpError::invalid(
            "eval_episodes",
            0,
            "must be >= 1 (the tables compare evaluation returns)",
        ));
    }
    let names: Vec<String> = match &opts.presets {
        Some(p) => p.clone(),
        None => opts.suite.presets().iter().map(|s| s.to_string()).collect(),
    };
    let mut jobs = Vec::new();
    let mut labels = Vec::with_capacity(names.len());
    let mut total_bytes = 0.0;
    for file_or_name in &names {
        let base = preset_config(file_or_name)?;
        // A config file is labelled by its `name`.
        let name = if file_or_name.ends_with(".toml") {
            &base.name
        } else {
            file_or_name
        };
        labels.push(name.clone());
        // Sizes before allocating: every run's config and result, with a return per training
        // and evaluation episode.
        let episodes = opts.episodes.unwrap_or(base.episodes);
        let episodes = base.max_steps.map_or(episodes, |m| episodes.min(m));
        let eval = opts.eval_episodes.unwrap_or(base.eval_episodes);
        let per_run = (std::mem::size_of::<(String, RunConfig)>()
            + std::mem::size_of::<RunResult>()) as f64
            + 8.0 * (episodes as f64 + eval as f64);
        total_bytes += opts.seeds as f64 * per_run;
        gprl_rl::RlError::check_bytes(
            || format!("compare with {} seeds per preset", opts.seeds),
            total_bytes,
        )?;
        for seed in 0..opts.seeds {
            let mut cfg = base.clone();
            cfg.seed = seed;
            if let Some(e) = opts.episodes {
                cfg.episodes = e;
            }
            if let Some(e) = opts.eval_episodes {
                cfg.eval_episodes = e;
            }
            if let Some(every) = opts.solve_check_every {
                cfg.solve_check = Some(crate::config::SolveCheck {
                    every_episodes: every,
                    episodes: opts.solve_check_episodes.unwrap_or(10),
                    threshold: opts.suite.solved_threshold(),
                    stop_when_solved: opts.stop_when_solved,
                    keep_best: opts.keep_best,
                    keep_checking: false,
                });
            }
            cfg.validate()?;
            jobs.push((name.clone(), cfg));
        }
    }
    // GP runs are the longest: start them first.
    jobs.sort_by_key(|(_, c)| match c.agent {
        AgentConfig::Gpq(_) => 0,
        AgentConfig::Sac(_) | AgentConfig::Imitation(_) => 1,
        AgentConfig::Dqn(_) => 1,
        AgentConfig::Random {} => 2,
    });
    let exec = || -> Vec<Result<JobEnd>> {
        jobs.par_iter()
            .map(|(name, cfg)| {
                if stop.load(Ordering::Relaxed) {
                    return Ok(JobEnd::NotStarted);
                }
                Ok(match run_one(cfg, name, stop)? {
                    Some(r) => {
                        progress(&r);
                        JobEnd::Finished(Box::new(r))
                    }
                    None => JobEnd::Abandoned,
                })
            })
            .collect()
    };
    let results = match opts.threads {
        Some(t) => rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build()
            .map_err(|e| ExpError::invalid("threads", t, e.to_string()))?
            .install(exec),
        None => exec(),
    };
    let ends: Vec<JobEnd> = results.into_iter().collect::<Result<_>>()?;
    let (mut abandoned, mut not_started) = (0, 0);
    let mut runs: Vec<RunResult> = Vec::with_capacity(ends.len());
    for end in ends {
        match end {
            JobEnd::Finished(r) => runs.push(*r),
            JobEnd::Abandoned => abandoned += 1,
            JobEnd::NotStarted => not_started += 1,
        }
    }
    let interrupted = (abandoned + not_started > 0).then_some(Interruption {
        finished: runs.len(),
        abandoned,
        not_started,
    });
    Ok(build_report(
        opts.suite,
        opts.seeds,
        &labels,
        runs,
        interrupted,
    ))
}

/// Merge the reports of separate `compare` calls on the same suite (for example an expensive
/// agent run on its own and the random baseline) into one report whose rows — p-values against
/// random and stability counts included — are recomputed from the pooled runs. Rows keep the
/// order in which presets first appear; the same (preset, seed) twice is an error.
pub fn merge(reports: Vec<CompareReport>) -> Result<CompareReport> {
    let Some(first) = reports.first() else {
        return Err(ExpError::invalid(
            "merge",
            "[]",
            "needs at least one report",
        ));
    };
    let suite = first.suite;
    let machine = first.machine.clone();
    let mut labels: Vec<String> = Vec::new();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut seeds = 0;
    for r in reports {
        if r.suite != suite {
            return Err(ExpError::invalid(
                "merge",
                format!("{:?}", r.suite),
                format!("all reports must be of suite {suite:?}"),
            ));
        }
        seeds = seeds.max(r.seeds);
        for row in &r.rows {
            if !labels.contains(&row.preset) {
                labels.push(row.preset.clone());
            }
        }
        for run in r.runs {
            if runs
                .iter()
                .any(|x| x.preset == run.preset && x.seed == run.seed)
            {
                return Err(ExpError::invalid(
                    "merge",
                    format!("{} seed {}", run.preset, run.seed),
                    "appears in two reports",
                ));
            }
            runs.push(run);
        }
    }
    let rows = table_rows(&labels, &runs, suite.solved_threshold());
    Ok(CompareReport {
        suite,
        seeds,
        machine,
        rows,
        runs,
        interrupted: None,
    })
}

/// Aggregate runs into table rows (in the order of `presets`).
pub fn table_rows(presets: &[String], runs: &[RunResult], threshold: f64) -> Vec<CompareRow> {
    let random_eval: Vec<f64> = runs
        .iter()
        .filter(|r| r.agent == "RANDOM")
        .flat_map(|r| r.eval_returns.clone())
        .collect();
    let mut rows = Vec::new();
    for p in presets {
        let mine: Vec<&RunResult> = runs.iter().filter(|r| &r.preset == p).collect();
        if mine.is_empty() {
            continue;
        }
        let train: Vec<f64> = mine.iter().flat_map(|r| r.train_returns.clone()).collect();
        let eval: Vec<f64> = mine.iter().flat_map(|r| r.eval_returns.clone()).collect();
        let (tm, ts) = mean_std(&train);
        let (em, es) = mean_std(&eval);
        let is_random = mine[0].agent == "RANDOM";
        let test = |x: &[f64]| -> Option<f64> {
            if is_random || random_eval.is_empty() || x.is_empty() {
                None
            } else {
                mann_whitney_greater(x, &random_eval, Method::Auto)
                    .ok()
                    .map(|r| r.p_value)
            }
        };
        let p_value = test(&eval);
        let per_seed: Vec<f64> = mine.iter().map(|r| mean_std(&r.eval_returns).0).collect();
        let stable = mine
            .iter()
            .filter(|r| test(&r.eval_returns).is_some_and(|p| p < 0.05))
            .count();
        let steps: u64 = mine.iter().map(|r| r.train_steps).sum();
        let twall: f64 = mine.iter().map(|r| r.train_wall_s).sum();
        let solved_times: Vec<f64> = mine.iter().filter_map(|r| r.time_to_solve_s).collect();
        let solved_steps: Vec<f64> = mine
            .iter()
            .filter_map(|r| r.steps_to_solve.map(|s| s as f64))
            .collect();
        rows.push(CompareRow {
            agent: mine[0].agent.clone(),
            preset: p.clone(),
            seeds: mine.len(),
            train_mean: tm,
            train_std: ts,
            train_max: train.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            eval_mean: em,
            eval_std: es,
            eval_max: eval.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            p_value,
            sig_btr: p_value.map(|p| p < 0.05),
            stable_runs: stable,
            solved_runs: per_seed.iter().filter(|m| **m >= threshold).count(),
            eval_mean_per_seed: per_seed,
            train_wall_s: twall / mine.len() as f64,
            eval_wall_s: mine.iter().map(|r| r.eval_wall_s).sum::<f64>() / mine.len() as f64,
            wall_s_per_step: if steps > 0 {
                twall / steps as f64
            } else {
                f64::NAN
            },
            peak_mem_mib: mine.iter().filter_map(|r| r.peak_mem_mib).reduce(f64::max),
            energy_kj: {
                let e: Vec<f64> = mine.iter().filter_map(|r| r.energy_kj).collect();
                (!e.is_empty() && e.len() == mine.len())
                    .then(|| e.iter().sum::<f64>() / e.len() as f64)
            },
            steps_to_solve: (!solved_steps.is_empty())
                .then(|| solved_steps.iter().sum::<f64>() / solved_steps.len() as f64),
            time_to_solve_s: if solved_times.is_empty() {
                None
            } else {
                Some(solved_times.iter().sum::<f64>() / solved_times.len() as f64)
            },
        });
    }
    rows
}

impl CompareReport {
    /// The row's algorithm label; rows that share an agent label (a merged report with one agent
    /// at two budgets, say) are told apart by their preset: `DQN (MLP) [lunarlander-dqn-mlp-1e5]`.
    pub fn row_label(&self, i: usize) -> String {
        let r = &self.rows[i];
        if self.rows.iter().filter(|o| o.agent == r.agent).count() > 1 {
            format!("{} [{}]", r.agent, r.preset)
        } else {
            r.agent.clone()
        }
    }

    /// Tables 4.1 / 4.3 (returns) and 4.2 / 4.4 (time, memory, energy) as Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Machine: {}. Seeds: {}. Returns pooled over seeds; p: one-tailed rank-sum vs random.\n\n",
            self.machine, self.seeds
        );
        s.push_str("| Algorithm | Train avg ± sd | Train max | Eval avg ± sd | Eval max | p vs random | Sig. BTR | stable runs | solved runs |\n|---|---|---|---|---|---|---|---|---|\n");
        for (i, r) in self.rows.iter().enumerate() {
            s.push_str(&format!(
                "| {} | {:.2} ± {:.2} | {:.2} | {:.2} ± {:.2} | {:.2} | {} | {} | {}/{} | {}/{} |\n",
                self.row_label(i),
                r.train_mean,
                r.train_std,
                r.train_max,
                r.eval_mean,
                r.eval_std,
                r.eval_max,
                r.p_value.map(|p| format!("{p:.2e}")).unwrap_or_else(|| "NA".into()),
                r.sig_btr.map(|b| if b { "True" } else { "False" }.to_string()).unwrap_or_else(|| "NA".into()),
                r.stable_runs,
                r.seeds,
                r.solved_runs,
                r.seeds
            ));
        }
        s.push_str("\n| Algorithm | Train time (s) | s / step | Peak memory (MiB) | Energy (kJ) | Eval time (s) | Time to solve (s) | Steps to solve |\n|---|---|---|---|---|---|---|---|\n");
        for (i, r) in self.rows.iter().enumerate() {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2e} | {} | {} | {:.2} | {} | {} |\n",
                self.row_label(i),
                r.train_wall_s,
                r.wall_s_per_step,
                r.peak_mem_mib
                    .map(|m| format!("{m:.0}"))
                    .unwrap_or_else(|| "n/a".into()),
                r.energy_kj
                    .map(|e| format!("{e:.2}"))
                    .unwrap_or_else(|| "n/a".into()),
                r.eval_wall_s,
                r.time_to_solve_s
                    .map(|t| format!("{t:.1}"))
                    .unwrap_or_else(|| "n/a".into()),
                r.steps_to_solve
                    .map(|t| format!("{t:.0}"))
                    .unwrap_or_else(|| "n/a".into())
            ));
        }
        s.push_str("\n| Preset | Seed | Train episodes | Train steps | Eval mean | Steps to solve | Best check: steps, mean | Evaluated policy |\n|---|---|---|---|---|---|---|---|\n");
        for r in &self.runs {
            let eval = gprl_rl::stats::mean_std(&r.eval_returns).0;
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.1} | {} | {} | {} |\n",
                r.preset,
                r.seed,
                r.train_returns.len(),
                r.train_steps,
                eval,
                r.steps_to_solve
                    .map(|t| t.to_string())
                    .unwrap_or_else(|| "n/a".into()),
                r.best_check
                    .as_ref()
                    .map(|b| format!("{}, {:.1}", b.steps, b.mean_return))
                    .unwrap_or_else(|| "n/a".into()),
                if r.kept_best { "best check" } else { "final" }
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(preset: &str, agent: &str, seed: u64, eval: Vec<f64>) -> RunResult {
        RunResult {
            preset: preset.into(),
            agent: agent.into(),
            seed,
            train_returns: eval.clone(),
            eval_returns: eval,
            train_wall_s: 1.0,
            eval_wall_s: 0.1,
            train_steps: 10,
            peak_mem_mib: Some(5.0),
            neg_elbo: vec![],
            q_at_start: None,
            time_to_solve_s: None,
            energy_kj: None,
            steps_to_solve: None,
            best_check: None,
            kept_best: false,
        }
    }

    #[test]
    fn rows_pool_seeds_and_count_stable_runs() {
        let runs = vec![
            run("r", "RANDOM", 0, vec![20.0, 22.0, 18.0, 25.0, 21.0, 19.0]),
            run(
                "g",
                "GP-Q",
                0,
                vec![500.0, 480.0, 490.0, 499.0, 470.0, 495.0],
            ),
            run("g", "GP-Q", 1, vec![20.5, 21.5, 19.5, 22.5, 18.5, 23.5]),
        ];
        let rows = table_rows(&["g".into(), "r".into()], &runs, 475.0);
        assert_eq!(rows.len(), 2);
        let g = &rows[0];
        assert_eq!(g.seeds, 2);
        assert_eq!(g.stable_runs, 1);
        assert_eq!(g.solved_runs, 1);
        assert!(g.sig_btr.unwrap());
        assert!(rows[1].p_value.is_none());
        assert!((g.eval_max - 500.0).abs() < 1e-12);
        let md = CompareReport {
            suite: Suite::Cartpole,
            seeds: 2,
            machine: "m".into(),
            rows,
            runs,
            interrupted: None,
        }
        .to_markdown();
        assert!(md.contains("| GP-Q |") && md.contains("NA"));
    }

    #[test]
    fn merge_pools_runs_recomputes_p_values_and_refuses_duplicates() {
        let report = |runs: Vec<RunResult>, presets: &[&str]| {
            let names: Vec<String> = presets.iter().map(|s| s.to_string()).collect();
            CompareReport {
                suite: Suite::Cartpole,
                seeds: 1,
                machine: "m".into(),
                rows: table_rows(&names, &runs, 475.0),
                runs,
                interrupted: None,
            }
        };
        let a = report(vec![run("g", "GP-Q", 0, vec![500.0; 6])], &["g"]);
        let b = report(
            vec![run(
                "r",
                "RANDOM",
                0,
                vec![20.0, 22.0, 18.0, 25.0, 21.0, 19.0],
            )],
            &["r"],
        );
        assert!(a.rows[0].p_value.is_none());
        let m = merge(vec![a.clone(), b.clone()]).unwrap();
        assert_eq!(m.rows.len(), 2);
        assert_eq!(m.rows[0].agent, "GP-Q");
        assert!(m.rows[0].p_value.unwrap() < 0.05);
        assert_eq!(m.rows[0].stable_runs, 1);
        assert!(matches!(
            merge(vec![a.clone(), a]),
            Err(ExpError::InvalidConfig { .. })
        ));
        let mut lunar = b;
        lunar.suite = Suite::Lunarlander;
        assert!(merge(vec![m, lunar]).is_err());
        assert!(merge(vec![]).is_err());
    }

    #[test]
    fn rows_sharing_an_agent_label_are_told_apart_by_preset() {
        let runs = vec![
            run("dqn-1e5", "DQN (MLP)", 0, vec![100.0; 4]),
            run("dqn-3e5", "DQN (MLP)", 0, vec![200.0; 4]),
            run("r", "RANDOM", 0, vec![20.0; 4]),
        ];
        let names: Vec<String> = ["dqn-1e5", "dqn-3e5", "r"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let rep = CompareReport {
            suite: Suite::Lunarlander,
            seeds: 1,
            machine: "m".into(),
            rows: table_rows(&names, &runs, 200.0),
            runs,
            interrupted: None,
        };
        assert_eq!(rep.row_label(0), "DQN (MLP) [dqn-1e5]");
        assert_eq!(rep.row_label(1), "DQN (MLP) [dqn-3e5]");
        assert_eq!(rep.row_label(2), "RANDOM");
        let md = rep.to_markdown();
        assert_eq!(md.matches("| DQN (MLP) [dqn-1e5] |").count(), 2);
        assert_eq!(md.matches("| RANDOM |").count(), 2);
    }

    #[test]
    fn suites_name_existing_presets() {
        for s in [
            Suite::Cartpole,
            Suite::Lunarlander,
            Suite::Pendulum,
            Suite::Mountaincarcontinuous,
            Suite::Lunarlandercontinuous,
        ] {
            for p in s.presets() {
                preset_config(p).unwrap();
            }
        }
        assert!("nope".parse::<Suite>().is_err());
    }
}
