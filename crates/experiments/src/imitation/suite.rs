//! `gprl compare --suite csil` (issue 12 item 3): continuous CSIL against BC, IQ-Learn and SAC on
//! the true reward, per task × number of demonstrations × seed, each run an ordinary run folder
//! under `DIR/runs/` (a finished folder is read back instead of rerun, so an interrupted suite
//! resumes), and the report the paper's protocol asks for.
//!
//! Per task the suite records, once, 50 demonstration episodes of the task's default expert
//! (`gprl_imitation::demos::expert_for`; seeds 0–49) into `DIR/demos/TASK.json`: a run with N
//! demonstrations uses the first N, and **the demonstrator's score** is the mean return of all
//! 50. **The random score** is the mean of 50 episodes of uniform random actions (episode `i`:
//! reset seed `i`, actions from ChaCha8 seeded by `i`). A return R is normalised as
//! `(R − random) / (demonstrator − random)`.
//!
//! Every run has a solve check every `check_every` episodes (10 deterministic episodes of the
//! current policy, the learning curve) and ends with the run's 10-episode deterministic
//! evaluation of its final policy (**its score**). Per cell (task, method, N) the report gives
//! the scores over seeds, how many reach 0.9, **the best 25th percentile during learning** (at
//! each step where every seed has checked, the 25th percentile over seeds of each seed's latest
//! check — NumPy's linear percentile — and the best of those over the run), the median over seeds
//! of **env steps to first reach 0.9** (seeds that never do count as never; none when at least
//! half never do), and for CSIL the one-sided Mann-Whitney p of "CSIL's scores > BC's" with the
//! same demonstrations.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::run::ImitationRun;
use crate::config::RunConfig;
use crate::error::{ExpError, Result};
use crate::presets::preset_config;
use crate::results::{
    read_summary, resume_run, train_and_eval_interruptible, DEFAULT_RESUME_EVERY_S,
};

/// One task of the suite with its defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Task {
    /// The suite's name for it (`pendulum`, …).
    pub key: &'static str,
    /// The environment.
    pub env: &'static str,
    /// Numbers of demonstrations (the grid's demonstrations axis).
    pub demos: &'static [usize],
    /// Seeds per cell.
    pub seeds: u64,
    /// Online env steps per run.
    pub steps: u64,
    /// A solve check (the learning curve) every this many training episodes.
    pub check_every: u64,
}

/// The tasks: Pendulum-v1 with 1, 5 and 25 demonstrations × 10 seeds at 3·10⁴ steps (the issue's
/// grid); LunarLanderContinuous-v3 (3·10⁵ steps) and MountainCarContinuous-v0 (5·10⁴ steps) with 5
/// demonstrations × 5 seeds.
pub const TASKS: [Task; 3] = [
    Task {
        key: "pendulum",
        env: "Pendulum-v1",
        demos: &[1, 5, 25],
        seeds: 10,
        steps: 30_000,
        check_every: 5,
    },
    Task {
        key: "lunarlandercontinuous",
        env: "LunarLanderContinuous-v3",
        demos: &[5],
        seeds: 5,
        steps: 300_000,
        check_every: 10,
    },
    Task {
        key: "mountaincarcontinuous",
        env: "MountainCarContinuous-v0",
        demos: &[5],
        seeds: 5,
        steps: 50_000,
        check_every: 2,
    },
];

/// The methods: CSIL, BC and IQ-Learn from the demonstrations; SAC on the true reward (its
/// RL-Zoo preset, `<task>-sac`, at the suite's step budget).
pub const METHODS: [&str; 4] = ["csil", "bc", "iqlearn", "sac"];

/// Episodes of the demonstrator and of the random policy that fix the normalisation.
pub const SCORE_EPISODES: usize = 50;

/// What to run (empty / `None`: the defaults of [`TASKS`] and [`METHODS`]).
#[derive(Clone, Debug, Default)]
pub struct SuiteOptions {
    /// Task keys (default: all three).
    pub tasks: Vec<String>,
    /// Numbers of demonstrations (default: each task's).
    pub demos: Option<Vec<usize>>,
    /// Methods (default: all four).
    pub methods: Vec<String>,
    /// Seeds per cell (default: each task's).
    pub seeds: Option<u64>,
    /// Online env steps per run (default: each task's).
    pub steps: Option<u64>,
    /// Runs at a time.
    pub threads: usize,
    /// An expert per task key (`--expert` of `gprl demos record`) where the default is not wanted
    /// or there is none (LunarLanderContinuous-v3).
    pub experts: BTreeMap<String, String>,
}

/// The normalisation of one task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Task key.
    pub task: String,
    /// Environment.
    pub env: String,
    /// The demonstrator (the file's `expert`).
    pub expert: String,
    /// Mean return of the uniform random policy over [`SCORE_EPISODES`] episodes.
    pub random: f64,
    /// Mean return of the demonstrator over its [`SCORE_EPISODES`] recorded episodes.
    pub demonstrator: f64,
}

impl Baseline {
    /// `(r − random) / (demonstrator − random)`.
    pub fn normalise(&self, r: f64) -> f64 {
        (r - self.random) / (self.demonstrator - self.random)
    }
}

/// One run of the suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CsilRun {
    /// Task key.
    pub task: String,
    /// Method.
    pub method: String,
    /// Demonstrations used (`None` for SAC).
    pub demos: Option<usize>,
    /// Seed.
    pub seed: u64,
    /// The run folder.
    pub dir: String,
    /// Mean return of the final policy's deterministic evaluation.
    pub score: f64,
    /// `score` normalised.
    pub normalised: f64,
    /// Every solve check: (env steps, normalised mean return).
    pub checks: Vec<(u64, f64)>,
    /// Env steps of the first check at ≥ 0.9 normalised.
    pub steps_to_09: Option<u64>,
    /// Training wall seconds.
    pub train_wall_s: f64,
}

/// One row of the report: a task × method × demonstrations cell over its seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CsilCell {
    /// Task key.
    pub task: String,
    /// Method.
    pub method: String,
    /// Demonstrations (`None` for SAC).
    pub demos: Option<usize>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Normalised scores, seed order.
    pub normalised: Vec<f64>,
    /// Their mean.
    pub mean: f64,
    /// Their standard deviation (ddof 0).
    pub std: f64,
    /// Seeds scoring ≥ 0.9.
    pub at_least_09: usize,
    /// The best 25th percentile during learning (module docs).
    pub best_p25: Option<f64>,
    /// Env steps to first reach 0.9, per seed.
    pub steps_to_09: Vec<Option<u64>>,
    /// Their median (module docs).
    pub median_steps_to_09: Option<f64>,
    /// CSIL rows: one-sided Mann-Whitney p of CSIL's scores > BC's (same task and demos).
    pub p_gt_bc: Option<f64>,
    /// Median training wall seconds per run.
    pub median_train_wall_s: f64,
    /// The mean normalised learning curve: (env steps, mean over seeds of each seed's latest check).
    pub curve: Vec<(u64, f64)>,
}

/// The suite's report (`report.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CsilReport {
    /// Per task.
    pub baselines: Vec<Baseline>,
    /// Per cell, in task, demonstrations, method order.
    pub cells: Vec<CsilCell>,
    /// Every run.
    pub runs: Vec<CsilRun>,
}

fn task(key: &str) -> Result<Task> {
    TASKS.iter().copied().find(|t| t.key == key).ok_or_else(|| {
        ExpError::invalid(
            "task",
            key,
            "must be pendulum, lunarlandercontinuous or mountaincarcontinuous",
        )
    })
}

/// One planned run.
#[derive(Clone, Debug)]
struct Job {
    task: Task,
    method: String,
    demos: Option<usize>,
    seed: u64,
    steps: u64,
}

impl Job {
    fn name(&self) -> String {
        match self.demos {
            Some(n) => format!("{}-d{n}-{}-s{}", self.task.key, self.method, self.seed),
            None => format!("{}-{}-s{}", self.task.key, self.method, self.seed),
        }
    }
}

/// The suite's runs, checked before anything runs.
fn jobs(o: &SuiteOptions) -> Result<Vec<Job>> {
    let keys: Vec<String> = if o.tasks.is_empty() {
        TASKS.iter().map(|t| t.key.to_string()).collect()
    } else {
        o.tasks.clone()
    };
    let methods: Vec<String> = if o.methods.is_empty() {
        METHODS.iter().map(|m| m.to_string()).collect()
    } else {
        o.methods.clone()
    };
    for m in &methods {
        if !METHODS.contains(&m.as_str()) {
            return Err(ExpError::invalid(
                "method",
                m,
                "must be csil, bc, iqlearn or sac",
            ));
        }
    }
    if o.seeds == Some(0) {
        return Err(ExpError::invalid("seeds", 0, "must be at least 1"));
    }
    if o.steps == Some(0) {
        return Err(ExpError::invalid("steps", 0, "must be at least 1"));
    }
    let mut out = Vec::new();
    for k in &keys {
        let t = task(k)?;
        let demos: Vec<usize> = o.demos.clone().unwrap_or_else(|| t.demos.to_vec());
        for &n in &demos {
            if n == 0 || n > SCORE_EPISODES {
                return Err(ExpError::invalid(
                    "demos",
                    n,
                    format!("must be 1..={SCORE_EPISODES} (the recorded episodes)"),
                ));
            }
        }
        let seeds = o.seeds.unwrap_or(t.seeds);
        let steps = o.steps.unwrap_or(t.steps);
        for m in &methods {
            let ns: Vec<Option<usize>> = if m == "sac" {
                vec![None]
            } else {
                demos.iter().map(|&n| Some(n)).collect()
            };
            for n in ns {
                for seed in 0..seeds {
                    out.push(Job {
                        task: t,
                        method: m.clone(),
                        demos: n,
                        seed,
                        steps,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// Record (once) the task's demonstrations and fix (once) its normalisation.
fn baseline(dir: &Path, t: &Task, expert: Option<&str>) -> Result<Baseline> {
    let demos = demos_file(dir, t);
    if !demos.is_file() {
        let mut e = gprl_imitation::demos::expert_for(t.env, expert)?;
        let d =
            gprl_imitation::demos::record(t.env, e.as_mut(), SCORE_EPISODES, 0, &mut |_, _| {})?;
        d.write(&demos)?;
    }
    let d = gprl_imitation::demos::Demonstrations::read(&demos)?;
    if d.episodes.len() < SCORE_EPISODES {
        return Err(ExpError::invalid(
            "demos",
            demos.display(),
            format!(
                "holds {} episodes; the suite records {SCORE_EPISODES}",
                d.episodes.len()
            ),
        ));
    }
    Ok(Baseline {
        task: t.key.to_string(),
        env: t.env.to_string(),
        expert: d.expert.clone(),
        random: random_score(t.env)?,
        demonstrator: d.mean_return(),
    })
}

fn demos_file(dir: &Path, t: &Task) -> PathBuf {
    dir.join("demos").join(format!("{}.json", t.key))
}

/// The mean return of uniform random actions over [`SCORE_EPISODES`] episodes (module docs).
pub fn random_score(env_id: &str) -> Result<f64> {
    let mut env = gprl_envs::make(env_id)?;
    let (low, high) = match env.action_space() {
        gprl_envs::Space::Box { low, high } => (low, high),
        _ => {
            return Err(ExpError::invalid(
                "env",
                env_id,
                "has discrete actions; the CSIL suite's tasks are continuous",
            ))
        }
    };
    let mut total = 0.0;
    let mut a = vec![0.0; low.len()];
    for i in 0..SCORE_EPISODES as u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(i);
        env.reset(Some(i))?;
        loop {
            for (j, v) in a.iter_mut().enumerate() {
                *v = low[j] + (high[j] - low[j]) * rng.random::<f64>();
            }
            let act = gprl_envs::Action::Continuous(gprl_envs::Vector::from_slice(&a)?);
            let st = env.step(&act)?;
            total += st.reward;
            if st.terminated || st.truncated {
                break;
            }
        }
    }
    Ok(total / SCORE_EPISODES as f64)
}

/// The run file of a job.
fn job_config(dir: &Path, j: &Job, b: &Baseline) -> Result<RunConfig> {
    let mut cfg = if j.method == "sac" {
        let mut c = preset_config(&format!("{}-sac", j.task.key))?;
        c.seed = j.seed;
        // SAC learns for the suite's whole budget (total_timesteps follows the cap)
        c.set_max_steps(j.steps);
        // the step budget binds, not the preset's episode count
        c.episodes = c.episodes.max(j.steps);
        c
    } else {
        let mut r = ImitationRun::new(&j.method, j.task.env, demos_file(dir, &j.task), j.seed);
        r.n_demos = j.demos;
        r.steps = j.steps;
        r.run_config()?
    };
    cfg.name = j.name();
    cfg.solve_check = Some(gprl_rl::config::SolveCheck {
        every_episodes: j.task.check_every,
        episodes: 10,
        threshold: b.random + 0.9 * (b.demonstrator - b.random),
        stop_when_solved: false,
        keep_best: false,
        keep_checking: true,
    });
    cfg.validate()?;
    Ok(cfg)
}

/// Read a finished run folder back (`None` if the folder holds no finished run).
fn read_run(folder: &Path, j: &Job, b: &Baseline) -> Result<Option<CsilRun>> {
    let Ok(s) = read_summary(folder) else {
        return Ok(None);
    };
    if s.interrupted.is_some() {
        return Ok(None);
    }
    let Some(eval) = &s.eval else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(folder.join("checks.csv")).unwrap_or_default();
    let mut checks = Vec::new();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if let (Some(st), Some(r)) = (c.get(1), c.get(3)) {
            if let (Ok(st), Ok(r)) = (st.parse::<u64>(), r.parse::<f64>()) {
                checks.push((st, b.normalise(r)));
            }
        }
    }
    let steps_to_09 = checks.iter().find(|c| c.1 >= 0.9).map(|c| c.0);
    Ok(Some(CsilRun {
        task: j.task.key.to_string(),
        method: j.method.clone(),
        demos: j.demos,
        seed: j.seed,
        dir: folder.display().to_string(),
        score: eval.mean_return,
        normalised: b.normalise(eval.mean_return),
        checks,
        steps_to_09,
        train_wall_s: s.train_wall_s,
    }))
}

/// Run the suite into `dir` (module docs): the demonstrations and baselines first, then every
/// run not finished there (`threads` at a time; an interrupted run continues from its resume
/// point, and an unfinished folder without one is replaced), then the report. `progress` gets one line per run.
/// After `stop` the runs in flight end early and the report covers the finished runs.
pub fn run_suite(
    dir: &Path,
    o: &SuiteOptions,
    progress: &(dyn Fn(&str) + Sync),
    stop: &AtomicBool,
) -> Result<CsilReport> {
    let jobs = jobs(o)?;
    // Every task's expert is found before anything is written (a missing one is one error).
    for j in &jobs {
        if !demos_file(dir, &j.task).is_file() {
            gprl_imitation::demos::expert_for(
                j.task.env,
                o.experts.get(j.task.key).map(String::as_str),
            )?;
        }
    }
    for k in o.experts.keys() {
        task(k)?;
    }
    std::fs::create_dir_all(dir.join("runs")).map_err(|e| ExpError::io(dir, e))?;
    let mut baselines: BTreeMap<&str, Baseline> = BTreeMap::new();
    for j in &jobs {
        if !baselines.contains_key(j.task.key) {
            let b = baseline(dir, &j.task, o.experts.get(j.task.key).map(String::as_str))?;
            progress(&format!(
                "{}: random {:.2}, demonstrator {:.2} ({})",
                b.task, b.random, b.demonstrator, b.expert
            ));
            baselines.insert(j.task.key, b);
        }
    }
    // Every config is built (and the demonstrations checked) before any run starts.
    let cfgs: Vec<RunConfig> = jobs
        .iter()
        .map(|j| job_config(dir, j, &baselines[j.task.key]))
        .collect::<Result<_>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(o.threads.max(1))
        .build()
        .map_err(|e| ExpError::invalid("threads", o.threads, e.to_string()))?;
    let runs: Vec<Option<CsilRun>> = pool.install(|| {
        jobs.par_iter()
            .zip(cfgs.par_iter())
            .map(|(j, cfg)| {
                let b = &baselines[j.task.key];
                let folder = dir.join("runs").join(j.name());
                // A folder of this run with another config (the suite's settings or gprl
                // changed) is never reused: a finished one is an error, an unfinished one rerun.
                let same = crate::results::read_config(&folder).is_ok_and(|c| c == *cfg);
                if let Some(r) = read_run(&folder, j, b)? {
                    if !same {
                        return Err(ExpError::RunDir {
                            path: folder.display().to_string(),
                            why: "holds a finished run of another config (the suite's settings \
                                  or gprl changed since): remove it, or use another --out"
                                .into(),
                        });
                    }
                    return Ok(Some(r));
                }
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return Ok(None);
                }
                let (s, _) = if same && folder.join("resume.json").is_file() {
                    // An interrupted run with a resume point continues where it stopped.
                    resume_run(&folder, &mut [], stop, DEFAULT_RESUME_EVERY_S)?
                } else {
                    if folder.exists() {
                        std::fs::remove_dir_all(&folder).map_err(|e| ExpError::io(&folder, e))?;
                    }
                    train_and_eval_interruptible(cfg, Some(&folder), &mut [], stop)?
                };
                if s.interrupted.is_some() {
                    return Ok(None);
                }
                let r = read_run(&folder, j, b)?;
                if let Some(r) = &r {
                    progress(&format!(
                        "  done: {:<36} score {:>9.2} ({:>5.2} normalised), {:.0} s",
                        j.name(),
                        r.score,
                        r.normalised,
                        r.train_wall_s
                    ));
                }
                Ok(r)
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let runs: Vec<CsilRun> = runs.into_iter().flatten().collect();
    Ok(report(baselines.into_values().collect(), runs))
}

/// NumPy's default (linear) percentile of `v` at `q` ∈ [0, 100].
pub fn percentile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    if s.is_empty() {
        return f64::NAN;
    }
    let h = (s.len() - 1) as f64 * q / 100.0;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    s[lo] + (h - lo as f64) * (s[hi] - s[lo])
}

/// Each seed's latest check at the union of the cell's check steps, where every seed has one.
fn aligned(runs: &[&CsilRun]) -> Vec<(u64, Vec<f64>)> {
    let mut steps: Vec<u64> = runs
        .iter()
        .flat_map(|r| r.checks.iter().map(|c| c.0))
        .collect();
    steps.sort_unstable();
    steps.dedup();
    steps
        .into_iter()
        .filter_map(|g| {
            let vals: Option<Vec<f64>> = runs
                .iter()
                .map(|r| r.checks.iter().rev().find(|c| c.0 <= g).map(|c| c.1))
                .collect();
            vals.map(|v| (g, v))
        })
        .collect()
}

/// The report over `runs` (module docs).
pub fn report(baselines: Vec<Baseline>, mut runs: Vec<CsilRun>) -> CsilReport {
    let order = |t: &str| TASKS.iter().position(|x| x.key == t).unwrap_or(usize::MAX);
    let morder = |m: &str| METHODS.iter().position(|x| *x == m).unwrap_or(usize::MAX);
    runs.sort_by(|a, b| {
        (
            order(&a.task),
            a.demos.unwrap_or(0),
            morder(&a.method),
            a.seed,
        )
            .cmp(&(
                order(&b.task),
                b.demos.unwrap_or(0),
                morder(&b.method),
                b.seed,
            ))
    });
    let mut keys: Vec<(String, Option<usize>, String)> = Vec::new();
    for r in &runs {
        let k = (r.task.clone(), r.demos, r.method.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut cells: Vec<CsilCell> = keys
        .iter()
        .map(|(t, n, m)| {
            let rs: Vec<&CsilRun> = runs
                .iter()
                .filter(|r| &r.task == t && r.demos == *n && &r.method == m)
                .collect();
            let normalised: Vec<f64> = rs.iter().map(|r| r.normalised).collect();
            let (mean, std) = gprl_rl::stats::mean_std(&normalised);
            let al = aligned(&rs);
            let best_p25 = al
                .iter()
                .map(|(_, v)| percentile(v, 25.0))
                .fold(None, |b: Option<f64>, x| Some(b.map_or(x, |b| b.max(x))));
            let curve = al
                .iter()
                .map(|(g, v)| (*g, v.iter().sum::<f64>() / v.len() as f64))
                .collect();
            let steps_to_09: Vec<Option<u64>> = rs.iter().map(|r| r.steps_to_09).collect();
            let st: Vec<f64> = steps_to_09
                .iter()
                .map(|s| s.map_or(f64::INFINITY, |v| v as f64))
                .collect();
            let median_steps_to_09 = Some(percentile(&st, 50.0)).filter(|v| v.is_finite());
            let mut walls: Vec<f64> = rs.iter().map(|r| r.train_wall_s).collect();
            walls.sort_by(|a, b| a.total_cmp(b));
            CsilCell {
                task: t.clone(),
                method: m.clone(),
                demos: *n,
                seeds: rs.iter().map(|r| r.seed).collect(),
                at_least_09: normalised.iter().filter(|v| **v >= 0.9).count(),
                normalised,
                mean,
                std,
                best_p25,
                steps_to_09,
                median_steps_to_09,
                p_gt_bc: None,
                median_train_wall_s: percentile(&walls, 50.0),
                curve,
            }
        })
        .collect();
    for i in 0..cells.len() {
        if cells[i].method != "csil" {
            continue;
        }
        let bc = cells
            .iter()
            .find(|c| c.method == "bc" && c.task == cells[i].task && c.demos == cells[i].demos)
            .map(|c| c.normalised.clone());
        if let Some(bc) = bc {
            cells[i].p_gt_bc = gprl_rl::stats::mann_whitney_greater(
                &cells[i].normalised,
                &bc,
                gprl_rl::stats::Method::Auto,
            )
            .ok()
            .map(|r| r.p_value);
        }
    }
    CsilReport {
        baselines,
        cells,
        runs,
    }
}

impl CsilReport {
    /// The report as Markdown: the normalisation, then one table row per cell.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "Normalised return: 0 = uniform random, 1 = the demonstrator (each the mean of 50 \
             episodes); a run's score is its final policy's 10-episode deterministic \
             evaluation.\n\n| task | random | demonstrator | expert |\n|---|---:|---:|---|\n",
        );
        for b in &self.baselines {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {} |\n",
                b.task, b.random, b.demonstrator, b.expert
            ));
        }
        s.push_str(
            "\n| task | demos | method | seeds | normalised mean ± sd | ≥ 0.9 | best p25 during \
             learning | median steps to 0.9 | p (> BC) | train s (median) |\n\
             |---|---:|---|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        for c in &self.cells {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.3} ± {:.3} | {}/{} | {} | {} | {} | {:.0} |\n",
                c.task,
                c.demos.map_or("-".into(), |n| n.to_string()),
                c.method,
                c.seeds.len(),
                c.mean,
                c.std,
                c.at_least_09,
                c.seeds.len(),
                c.best_p25.map_or("n/a".into(), |v| format!("{v:.3}")),
                c.median_steps_to_09
                    .map_or("never".into(), |v| format!("{v:.0}")),
                c.p_gt_bc.map_or("".into(), |p| format!("{p:.3}")),
                c.median_train_wall_s
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(method: &str, seed: u64, normalised: f64, checks: Vec<(u64, f64)>) -> CsilRun {
        CsilRun {
            task: "pendulum".into(),
            method: method.into(),
            demos: Some(5),
            seed,
            dir: String::new(),
            score: normalised,
            normalised,
            steps_to_09: checks.iter().find(|c| c.1 >= 0.9).map(|c| c.0),
            checks,
            train_wall_s: 1.0,
        }
    }

    #[test]
    fn percentiles_follow_numpy() {
        // numpy.percentile([1, 2, 3, 4], 25) = 1.75, [..., 50] = 2.5, of [5] = 5
        assert_eq!(percentile(&[4.0, 1.0, 3.0, 2.0], 25.0), 1.75);
        assert_eq!(percentile(&[4.0, 1.0, 3.0, 2.0], 50.0), 2.5);
        assert_eq!(percentile(&[5.0], 25.0), 5.0);
        assert!(percentile(&[1.0, f64::INFINITY], 50.0).is_infinite());
    }

    #[test]
    fn the_report_aligns_checks_and_tests_csil_against_bc() {
        let runs = vec![
            run("csil", 0, 0.95, vec![(1000, 0.2), (2000, 0.95)]),
            run("csil", 1, 0.92, vec![(1000, 0.5), (3000, 0.92)]),
            run("csil", 2, 0.97, vec![(1500, 0.91), (3000, 0.97)]),
            run("bc", 0, 0.6, vec![(1000, 0.6)]),
            run("bc", 1, 0.5, vec![(1000, 0.5)]),
            run("bc", 2, 0.4, vec![(1000, 0.4)]),
        ];
        let b = Baseline {
            task: "pendulum".into(),
            env: "Pendulum-v1".into(),
            expert: "x".into(),
            random: -1200.0,
            demonstrator: -150.0,
        };
        assert!((b.normalise(-150.0) - 1.0).abs() < 1e-12 && b.normalise(-1200.0) == 0.0);
        let r = report(vec![b], runs);
        assert_eq!(r.cells.len(), 2);
        let csil = &r.cells[0];
        assert_eq!(csil.method, "csil");
        // aligned at 1500 (every seed has checked): latest checks 0.2, 0.5, 0.91; at 2000:
        // 0.95, 0.5, 0.91; at 3000: 0.95, 0.92, 0.97
        assert_eq!(
            csil.curve.iter().map(|c| c.0).collect::<Vec<_>>(),
            vec![1500, 2000, 3000]
        );
        let p25_3000 = percentile(&[0.95, 0.92, 0.97], 25.0);
        assert!((csil.best_p25.unwrap() - p25_3000).abs() < 1e-12);
        assert_eq!(csil.steps_to_09, vec![Some(2000), Some(3000), Some(1500)]);
        assert_eq!(csil.median_steps_to_09, Some(2000.0));
        assert_eq!(csil.at_least_09, 3);
        // 3 vs 3, all of CSIL above BC: exact p = 1 / C(6, 3) = 0.05
        assert!((csil.p_gt_bc.unwrap() - 0.05).abs() < 1e-12);
        assert_eq!(r.cells[1].median_steps_to_09, None);
        assert!(r.to_markdown().contains("| pendulum | 5 | csil | 3 |"));
    }

    #[test]
    fn bad_options_are_refused_before_anything_runs() {
        let bad = |o: SuiteOptions, want: &str| {
            let e = jobs(&o).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        };
        bad(
            SuiteOptions {
                tasks: vec!["cartpole".into()],
                ..Default::default()
            },
            "pendulum",
        );
        bad(
            SuiteOptions {
                methods: vec!["gail".into()],
                ..Default::default()
            },
            "csil",
        );
        bad(
            SuiteOptions {
                demos: Some(vec![0]),
                ..Default::default()
            },
            "1..=50",
        );
        bad(
            SuiteOptions {
                seeds: Some(0),
                ..Default::default()
            },
            "at least 1",
        );
        let j = jobs(&SuiteOptions {
            tasks: vec!["pendulum".into()],
            ..Default::default()
        })
        .unwrap();
        // 3 demonstration counts × 3 imitation methods × 10 seeds + SAC × 10 seeds
        assert_eq!(j.len(), 3 * 3 * 10 + 10);
        assert_eq!(j[0].name(), "pendulum-d1-csil-s0");
        assert!(j.iter().any(|x| x.name() == "pendulum-sac-s9"));
    }
}
