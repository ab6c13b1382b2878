//! The sweep hand-off of the Ray backend (docs/design/sweeps.md, "The Ray hand-off contract"):
//! run one planned run in process and return its folder's files as JSON (what a Ray task
//! calls on a worker), and publish such files as a run folder, atomically (what the driver
//! calls for each task that returned).

use std::path::PathBuf;

use gprl_experiments::sweep::local;
use pyo3::prelude::*;

use super::errors::exp_err;

/// Run one planned run (a `PlannedRun` as JSON, an entry of `ray-plan.json`'s `runs`) in this
/// process, single-threaded, with the GIL released; return its run folder's files as JSON,
/// `{"id", "folder", "files": {name: text}}`. Raises `ValueError` for a run planned by another
/// gprl version, an id that does not match the config, or bad JSON / config; `RuntimeError` for
/// a run that fails (divergence, an agent that does not fit the environment); `OSError` for
/// file-system errors.
#[pyfunction]
fn run_planned_json(py: Python<'_>, planned: &str) -> PyResult<String> {
    py.detach(|| local::run_planned_json(planned))
        .map_err(exp_err)
}

/// Publish a run folder from the JSON [`run_planned_json`] returned, under `runs_dir`
/// (`DIR/runs`): written whole into a hidden temporary sibling and renamed into place, replacing
/// an unfinished folder of the same run. Returns the folder's path.
#[pyfunction]
fn write_run_files_json(py: Python<'_>, runs_dir: PathBuf, files: &str) -> PyResult<String> {
    let path = py
        .detach(|| local::write_run_files_json(&runs_dir, files))
        .map_err(exp_err)?;
    Ok(path.display().to_string())
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_planned_json, m)?)?;
    m.add_function(wrap_pyfunction!(write_run_files_json, m)?)?;
    Ok(())
}
