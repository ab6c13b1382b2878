//! The sweep hand-off of the Ray backend (docs/design/sweeps.md, "The Ray hand-off contract"):
//! run one planned run in process and return its folder's files as JSON (what a Ray task
//! calls on a worker), and publish such files as a run folder, atomically (what the driver
//! calls for each task that returned).

use std::ops::ControlFlow;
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
///
/// With `on_check`, `on_check(steps, episode, mean_return)` is called (with the GIL) after every
/// solve check; a true result ends training after that check (an Optuna pruner's decision): the
/// run is then evaluated and returned with a `pruned.json` file. An exception it raises ends the
/// run and is raised here.
#[pyfunction]
#[pyo3(signature = (planned, on_check = None))]
fn run_planned_json(
    py: Python<'_>,
    planned: &str,
    on_check: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let Some(cb) = on_check else {
        return py
            .detach(|| local::run_planned_json(planned))
            .map_err(exp_err);
    };
    let cb: Py<PyAny> = cb.unbind();
    let mut raised: Option<PyErr> = None;
    let out = py.detach(|| {
        local::run_planned_json_checked(planned, &mut |c| {
            Python::attach(|py| {
                let r = cb
                    .bind(py)
                    .call1((c.steps, c.episode, c.mean_return))
                    .and_then(|v| v.is_truthy());
                match r {
                    Ok(true) => ControlFlow::Break(()),
                    Ok(false) => ControlFlow::Continue(()),
                    Err(e) => {
                        raised.get_or_insert(e);
                        ControlFlow::Break(())
                    }
                }
            })
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    out.map_err(exp_err)
}

/// The search space of an Optuna sweep (a built-in name or a `.toml` path) as JSON: `name`,
/// `preset`, `axes` (dotted path → `{"uniform"|"log_uniform"|"int": [lo, hi]}` or
/// `{"choice": [...]}`), `seeds`, `search` (the `[search]` table with its defaults),
/// `sampler_seed`, `metric`. Raises `ValueError` for a sweep without `[search]` or an axis the
/// preset's config does not have.
#[pyfunction]
fn sweep_search_space_json(py: Python<'_>, sweep: &str) -> PyResult<String> {
    py.detach(|| {
        let spec = gprl_experiments::sweep::SweepSpec::load(sweep)?;
        let space = gprl_experiments::sweep::search_space(&spec)?;
        Ok::<_, gprl_experiments::ExpError>(serde_json::to_string(&space)?)
    })
    .map_err(exp_err)
}

/// The plan (JSON, as `ray-plan.json`'s runs and the report read it) of an Optuna sweep's
/// trials: `points_json` is a list of points, each a value for every search axis; every point
/// runs every seed. Raises `ValueError` for a point outside the search space.
#[pyfunction]
fn sweep_plan_trials_json(py: Python<'_>, sweep: &str, points_json: &str) -> PyResult<String> {
    py.detach(|| {
        let spec = gprl_experiments::sweep::SweepSpec::load(sweep)?;
        let points: Vec<std::collections::BTreeMap<String, serde_json::Value>> =
            serde_json::from_str(points_json)?;
        let plan = gprl_experiments::sweep::plan_trials(&spec, &points)?;
        Ok::<_, gprl_experiments::ExpError>(serde_json::to_string(&plan)?)
    })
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

/// A run config (JSON, as a planned run holds it) as a run file (TOML) that `gprl train
/// --config` and the presets lists of `gprl compare` and sweeps read. Raises `ValueError` for a
/// config that does not parse or validate.
#[pyfunction]
fn run_config_toml(config_json: &str) -> PyResult<String> {
    let cfg: gprl_experiments::config::RunConfig = serde_json::from_str(config_json)
        .map_err(|e| exp_err(gprl_experiments::ExpError::from(e)))?;
    cfg.validate().map_err(exp_err)?;
    cfg.to_toml().map_err(exp_err)
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_planned_json, m)?)?;
    m.add_function(wrap_pyfunction!(write_run_files_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_search_space_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan_trials_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_config_toml, m)?)?;
    Ok(())
}
