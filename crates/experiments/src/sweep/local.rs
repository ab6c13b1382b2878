//! Running planned runs: one run from its serialised description into files in memory
//! ([`run_planned`], what a Ray task calls on a worker), and the local backend ([`run_local`]:
//! the pending runs of a plan on a thread pool, each folder written as its run finishes).

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use super::folder::{run_state, runs_dir, RunFiles, RunState};
use super::plan::{run_id, Plan, PlannedRun, GPRL_VERSION};
use crate::error::{ExpError, Result};
use crate::results::{run_files, train_and_eval_interruptible};
use crate::rl_compare::{run_result, RunResult};
use gprl_rl::runner::{Callback, CheckRecord, Ctx};

/// Run one planned run, single-threaded, and return its run folder's files in memory: the
/// ordinary files ([`crate::results::run_files`] and `config.toml`), `run.json` (the planned
/// run) and `result.json` (its report record). `None` when `stop` cut it short (nothing is kept
/// of an unfinished run). Refused: a run planned by another gprl version, or whose id does not
/// match its config.
pub fn run_planned(run: &PlannedRun, stop: &AtomicBool) -> Result<Option<RunFiles>> {
    run_planned_checked(run, stop, &mut |_| ControlFlow::Continue(()))
}

/// [`run_planned`] that hands every solve check to `on_check` (an Optuna search's pruner, in
/// the Python package's driver); `Break` ends training after that check, and the run is then
/// evaluated and returned as usual, with a `pruned.json` file (`{"steps", "check"}`: where it
/// stopped).
pub fn run_planned_checked(
    run: &PlannedRun,
    stop: &AtomicBool,
    on_check: &mut dyn FnMut(&CheckRecord) -> ControlFlow<()>,
) -> Result<Option<RunFiles>> {
    if run.gprl_version != GPRL_VERSION {
        return Err(ExpError::invalid(
            "gprl_version",
            &run.gprl_version,
            format!(
                "the run was planned by gprl {}, this worker is gprl {GPRL_VERSION}",
                run.gprl_version
            ),
        ));
    }
    let id = run_id(&run.config)?;
    if id != run.id {
        return Err(ExpError::invalid(
            "id",
            &run.id,
            format!("does not match the run's config (its id is {id})"),
        ));
    }
    let meter = crate::energy::EnergyMeter::start();
    let mut hook = CheckHook {
        on_check,
        pruned_at: None,
    };
    let (summary, outcome) =
        train_and_eval_interruptible(&run.config, None, &mut [&mut hook], stop)?;
    let pruned_at = hook.pruned_at.take();
    if summary.interrupted.is_some() {
        return Ok(None);
    }
    let energy_kj = meter.and_then(|m| m.kj_since_start());
    let result = run_result(&run.variant, &summary, &outcome, energy_kj);
    let mut files: std::collections::BTreeMap<String, String> = run_files(&outcome, &summary)?
        .into_iter()
        .map(|(n, t)| (n.to_string(), t))
        .collect();
    files.insert("config.toml".into(), run.config.to_toml()?);
    files.insert("run.json".into(), serde_json::to_string_pretty(run)?);
    files.insert("result.json".into(), serde_json::to_string(&result)?);
    if let Some(check) = pruned_at {
        files.insert(
            "pruned.json".into(),
            serde_json::to_string_pretty(
                &serde_json::json!({"steps": check.steps, "check": check}),
            )?,
        );
    }
    Ok(Some(RunFiles {
        id: run.id.clone(),
        folder: run.folder.clone(),
        files,
    }))
}

/// Forwards solve checks to a closure and remembers the one it stopped at.
struct CheckHook<'a> {
    on_check: &'a mut dyn FnMut(&CheckRecord) -> ControlFlow<()>,
    pruned_at: Option<CheckRecord>,
}

impl Callback for CheckHook<'_> {
    fn on_step(&mut self, _: &Ctx<'_>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    fn on_check(&mut self, check: &CheckRecord) -> ControlFlow<()> {
        let flow = (self.on_check)(check);
        if flow.is_break() && self.pruned_at.is_none() {
            self.pruned_at = Some(check.clone());
        }
        flow
    }
}

/// [`run_planned_checked`] from and to JSON, never stopped by `stop`.
pub fn run_planned_json_checked(
    planned: &str,
    on_check: &mut dyn FnMut(&CheckRecord) -> ControlFlow<()>,
) -> Result<String> {
    let run: PlannedRun = serde_json::from_str(planned)?;
    let files = run_planned_checked(&run, &AtomicBool::new(false), on_check)?
        .ok_or_else(|| ExpError::invalid("run", &run.id, "stopped before it finished"))?;
    Ok(serde_json::to_string(&files)?)
}

/// [`run_planned`] from and to JSON: a [`PlannedRun`] in, a [`RunFiles`] out (the hand-off of
/// the Ray backend, docs/design/sweeps.md). Never stopped early.
pub fn run_planned_json(planned: &str) -> Result<String> {
    let run: PlannedRun = serde_json::from_str(planned)?;
    let files = run_planned(&run, &AtomicBool::new(false))?
        .ok_or_else(|| ExpError::invalid("run", &run.id, "stopped before it finished"))?;
    Ok(serde_json::to_string(&files)?)
}

/// Which runs of a sweep to run in this invocation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Shard {
    /// 0-based index of this shard.
    pub index: u64,
    /// Number of shards (0 or 1: every run).
    pub count: u64,
}

impl Shard {
    /// Whether run `id` is in this shard (by its id, not its position: stable when the plan grows).
    pub fn contains(&self, id: &str) -> bool {
        self.count <= 1 || u64::from_str_radix(id, 16).unwrap_or(0) % self.count == self.index
    }
}

/// What became of a planned run in one invocation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum RunEnd {
    /// Finished in an earlier invocation.
    Skipped,
    /// Ran and finished now; its folder is written.
    Done,
    /// Failed with this error (not retried in this invocation; rerun by the next).
    Failed {
        /// The error, one line.
        error: String,
    },
    /// Stopped in flight by the stop flag; nothing kept.
    Abandoned,
    /// Not started: stopped before it.
    NotStarted,
    /// Not finished and left to another shard.
    OtherShard,
}

/// The end of every run of the plan, in plan order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LocalOutcome {
    /// (run id, end).
    pub ends: Vec<(String, RunEnd)>,
}

impl LocalOutcome {
    /// How many runs ended as `pred` says.
    pub fn count(&self, pred: impl Fn(&RunEnd) -> bool) -> usize {
        self.ends.iter().filter(|(_, e)| pred(e)).count()
    }
}

/// The runs of `plan` that still need running in `dir` (missing or unfinished), in `shard`.
pub fn pending<'a>(dir: &Path, plan: &'a Plan, shard: Shard) -> Vec<&'a PlannedRun> {
    plan.runs
        .iter()
        .filter(|r| shard.contains(&r.id) && run_state(dir, r) != RunState::Finished)
        .collect()
}

/// The local backend: run the pending runs of `plan` (in `shard`) on `threads` worker threads,
/// one run per thread (every run is single-threaded, so its results equal a serial run's), and
/// write each run's folder under `dir/runs/` as soon as it finishes. A failed run is recorded and
/// the others go on. Once `stop` is set the runs in flight stop at their next env step and are
/// dropped, and no more start. `progress` is called (from worker threads) after each run ends.
/// The manifest must have been written ([`super::folder::write_manifest`]).
pub fn run_local(
    dir: &Path,
    plan: &Plan,
    shard: Shard,
    threads: usize,
    progress: &(dyn Fn(&PlannedRun, &RunEnd) + Sync),
    stop: &AtomicBool,
) -> Result<LocalOutcome> {
    if threads == 0 {
        return Err(ExpError::invalid("threads", 0, "must be >= 1"));
    }
    let runs = runs_dir(dir);
    let states: Vec<RunState> = plan.runs.iter().map(|r| run_state(dir, r)).collect();
    let todo: Vec<usize> = (0..plan.runs.len())
        .filter(|&i| shard.contains(&plan.runs[i].id) && states[i] != RunState::Finished)
        .collect();
    let ends: Mutex<Vec<Option<RunEnd>>> = Mutex::new(vec![None; plan.runs.len()]);
    let exec = || {
        todo.par_iter().for_each(|&i| {
            let run = &plan.runs[i];
            let end = if stop.load(Ordering::Relaxed) {
                RunEnd::NotStarted
            } else {
                match run_planned(run, stop).and_then(|f| f.map(|f| f.write(&runs)).transpose()) {
                    Ok(Some(_)) => RunEnd::Done,
                    Ok(None) => RunEnd::Abandoned,
                    Err(e) => RunEnd::Failed {
                        error: e.to_string().replace('\n', " "),
                    },
                }
            };
            progress(run, &end);
            if let Ok(mut v) = ends.lock() {
                v[i] = Some(end);
            }
        })
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ExpError::invalid("threads", threads, e.to_string()))?
        .install(exec);
    let ends = ends.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(LocalOutcome {
        ends: plan
            .runs
            .iter()
            .zip(ends)
            .zip(states)
            .map(|((r, e), s)| {
                let end = e.unwrap_or(if s == RunState::Finished {
                    RunEnd::Skipped
                } else {
                    RunEnd::OtherShard
                });
                (r.id.clone(), end)
            })
            .collect(),
    })
}

/// The report records of every finished run of `plan` in `dir`, in plan order.
pub fn finished_results(dir: &Path, plan: &Plan) -> Result<Vec<RunResult>> {
    plan.runs
        .iter()
        .filter(|r| run_state(dir, r) == RunState::Finished)
        .map(|r| super::folder::read_result(dir, r))
        .collect()
}

/// Publish a run folder from [`RunFiles`] JSON (what [`run_planned_json`] returned on a worker)
/// under `runs_dir`, atomically ([`RunFiles::write`]): the Ray driver's write. Returns the folder.
pub fn write_run_files_json(runs_dir: &Path, files: &str) -> Result<std::path::PathBuf> {
    let f: RunFiles = serde_json::from_str(files)?;
    f.write(runs_dir)
}
