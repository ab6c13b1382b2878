//! A sweep's output folder:
//!
//! ```text
//! DIR/sweep.json                 the manifest: the sweep's name, gprl version, every planned run
//! DIR/runs/PRESET-sSEED-ID/      one ordinary run folder per run (config.toml, episodes.csv,
//!                                updates.csv, checks.csv, summary.json, checkpoint.json) plus
//!                                run.json (the planned run) and result.json (its report record)
//! DIR/report/                    report.json, tables.md and the figures, rebuilt from every
//!                                finished run at the end of each invocation
//! ```
//!
//! Resume rules: a run is *finished* when its folder holds `run.json` with its id, a
//! `summary.json` of a complete run (not interrupted) and `result.json`; it is then skipped. A
//! folder of a run that is not finished (a summary deleted, a file cut short) is rerun and
//! replaced. The folder belongs to the sweep named in its manifest: another name is refused, and
//! so is a plan that no longer holds every run the manifest planned (a changed sweep file, another
//! gprl version); a plan that only adds runs (an extended grid, more seeds) is accepted and the
//! manifest grows.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::plan::{Plan, PlannedRun, GPRL_VERSION};
use crate::error::{ExpError, Result};
use crate::results::{read_summary, RunSummary};
use crate::rl_compare::RunResult;

/// `DIR/sweep.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Format version of this file (1).
    pub format: u32,
    /// The sweep's name.
    pub name: String,
    /// The gprl version that wrote it.
    pub gprl_version: String,
    /// Every run planned so far (id → folder name), the union over the invocations.
    pub runs: BTreeMap<String, String>,
}

/// What a planned run's folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunState {
    /// No folder.
    Missing,
    /// A folder without a complete run (it is rerun and replaced).
    Unfinished,
    /// A complete run (it is skipped).
    Finished,
}

/// The files of one run folder, in memory: what [`super::run_planned`] returns and
/// [`RunFiles::write`] publishes (so a worker without the output folder can run it and the
/// driver write it).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunFiles {
    /// The run id.
    pub id: String,
    /// The folder name under `DIR/runs/`.
    pub folder: String,
    /// File name → contents (text).
    pub files: BTreeMap<String, String>,
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T> {
    r.map_err(|e| ExpError::io(path, e))
}

fn dir_err(dir: &Path, why: impl Into<String>) -> ExpError {
    ExpError::SweepDir {
        path: dir.display().to_string(),
        why: why.into(),
    }
}

/// Where the run folders of the sweep folder `dir` go.
pub fn runs_dir(dir: &Path) -> PathBuf {
    dir.join("runs")
}

/// Check that `dir` can hold the sweep of `plan`: absent, empty, or a folder of the same sweep
/// whose manifest's runs are all still planned. Returns the manifest to write (the union of the
/// manifest's runs and the plan's). Writes nothing.
pub fn check_dir(dir: &Path, plan: &Plan) -> Result<Manifest> {
    let mut manifest = Manifest {
        format: 1,
        name: plan.name.clone(),
        gprl_version: GPRL_VERSION.to_string(),
        runs: plan
            .runs
            .iter()
            .map(|r| (r.id.clone(), r.folder.clone()))
            .collect(),
    };
    if !dir.exists() {
        return Ok(manifest);
    }
    if !dir.is_dir() {
        return Err(dir_err(dir, "exists and is not a folder"));
    }
    let p = dir.join("sweep.json");
    if !p.is_file() {
        if io(dir, std::fs::read_dir(dir))?.next().is_some() {
            return Err(dir_err(
                dir,
                "is not empty and holds no sweep.json: not a sweep folder; refusing to write in it",
            ));
        }
        return Ok(manifest);
    }
    let old: Manifest = serde_json::from_str(&io(&p, std::fs::read_to_string(&p))?)
        .map_err(|e| dir_err(dir, format!("sweep.json is not a sweep manifest ({e})")))?;
    if old.name != plan.name {
        return Err(dir_err(
            dir,
            format!(
                "belongs to sweep '{}', not '{}'; choose another --out",
                old.name, plan.name
            ),
        ));
    }
    let dropped: Vec<&String> = old
        .runs
        .iter()
        .filter(|(id, _)| !manifest.runs.contains_key(*id))
        .map(|(_, folder)| folder)
        .collect();
    if !dropped.is_empty() {
        let version = if old.gprl_version != GPRL_VERSION {
            format!(
                " (it was planned by gprl {}, this is gprl {GPRL_VERSION}: run ids include the version)",
                old.gprl_version
            )
        } else {
            String::new()
        };
        return Err(dir_err(
            dir,
            format!(
                "the sweep file changed since this folder was written: {} of its {} planned runs \
                 are no longer planned (first: {}){version}; a sweep may only add runs — restore \
                 the file or choose another --out",
                dropped.len(),
                old.runs.len(),
                dropped[0]
            ),
        ));
    }
    manifest.runs.extend(old.runs);
    Ok(manifest)
}

/// Write the manifest (atomically: a temporary file renamed over the old one).
pub fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    io(dir, std::fs::create_dir_all(runs_dir(dir)))?;
    let p = dir.join("sweep.json");
    let tmp = dir.join(format!(".sweep.json.tmp-{}-0", std::process::id()));
    io(&tmp, std::fs::write(&tmp, serde_json::to_string_pretty(m)?))?;
    io(&p, std::fs::rename(&tmp, &p))
}

/// The state of `run`'s folder in the sweep folder `dir`.
pub fn run_state(dir: &Path, run: &PlannedRun) -> RunState {
    let d = runs_dir(dir).join(&run.folder);
    if !d.exists() {
        return RunState::Missing;
    }
    let finished = (|| -> Option<()> {
        let planned: PlannedRun =
            serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).ok()?).ok()?;
        let summary: RunSummary = read_summary(&d).ok()?;
        let _: RunResult =
            serde_json::from_str(&std::fs::read_to_string(d.join("result.json")).ok()?).ok()?;
        (planned.id == run.id && summary.interrupted.is_none() && summary.eval.is_some())
            .then_some(())
    })();
    if finished.is_some() {
        RunState::Finished
    } else {
        RunState::Unfinished
    }
}

/// The report record of a finished run.
pub fn read_result(dir: &Path, run: &PlannedRun) -> Result<RunResult> {
    let p = runs_dir(dir).join(&run.folder).join("result.json");
    Ok(serde_json::from_str(&io(&p, std::fs::read_to_string(&p))?)?)
}

impl RunFiles {
    /// Publish the run folder `runs_dir/FOLDER` atomically: the files are written to a hidden
    /// temporary sibling and renamed into place; an unfinished folder of the same run already
    /// there is replaced (moved aside, then removed). Returns the folder.
    pub fn write(&self, runs_dir: &Path) -> Result<PathBuf> {
        if self.folder.is_empty()
            || self.folder.starts_with('.')
            || self.folder.contains(['/', '\\'])
        {
            return Err(dir_err(
                runs_dir,
                format!("bad run folder name '{}'", self.folder),
            ));
        }
        for name in self.files.keys() {
            if name.is_empty() || name.starts_with('.') || name.contains(['/', '\\']) {
                return Err(dir_err(runs_dir, format!("bad run file name '{name}'")));
            }
        }
        io(runs_dir, std::fs::create_dir_all(runs_dir))?;
        crate::results::remove_stale_temp_dirs(runs_dir, &self.folder);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let tag = format!("{}-{nanos}", std::process::id());
        let tmp = runs_dir.join(format!(".{}.tmp-{tag}", self.folder));
        io(&tmp, std::fs::create_dir(&tmp))?;
        let written = (|| -> Result<PathBuf> {
            for (name, text) in &self.files {
                let p = tmp.join(name);
                io(&p, std::fs::write(&p, text))?;
            }
            let dest = runs_dir.join(&self.folder);
            if dest.exists() {
                let old = runs_dir.join(format!(".{}.old-{tag}", self.folder));
                io(&dest, std::fs::rename(&dest, &old))?;
                io(&dest, std::fs::rename(&tmp, &dest))?;
                let _ = std::fs::remove_dir_all(&old);
            } else {
                io(&dest, std::fs::rename(&tmp, &dest))?;
            }
            Ok(dest)
        })();
        if written.is_err() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        written
    }
}
