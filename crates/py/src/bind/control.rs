//! Planners from Python: Monte Carlo posterior policy iteration (CEM … LBPS) on a Python cost
//! function, the built-in test functions, and MPC on gprl's own envs (in Rust, GIL released).

use gprl_control::blackbox::{optimize, OptimizeConfig};
use gprl_control::mpc::{plan, PlanConfig};
use gprl_control::priors::{Gaussian, Policy};
use gprl_control::solver::{iterate, MethodConfig, Workspace};
use gprl_control::ControlError;
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;

fn ctrl_err(e: ControlError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("invalid configuration JSON: {e}"))
}

/// Minimise `f` (a callable taking a `[K, d]` float64 array, returning `K` costs) with a
/// Gaussian search distribution `N(x0, init_var I)` updated by `method` (JSON `MethodConfig`,
/// e.g. `{"method": "lbps", "lbps_delta": 0.5}`) for `iters` iterations of `samples` draws.
/// Returns a dict: `x` (final mean), `best_x`, `best_cost`, `mean_costs` (per iteration).
#[pyfunction]
#[pyo3(signature = (f, x0, method, samples = 100, iters = 50, init_var = 0.5, seed = 0, diagonal = None))]
#[allow(clippy::too_many_arguments)]
fn minimize<'py>(
    py: Python<'py>,
    f: &Bound<'py, PyAny>,
    x0: Vec<f64>,
    method: &str,
    samples: usize,
    iters: usize,
    init_var: f64,
    seed: u64,
    diagonal: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let method: MethodConfig = serde_json::from_str(method).map_err(json_err)?;
    method.validate(samples).map_err(ctrl_err)?;
    let d = x0.len();
    if d == 0 || x0.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(
            "x0 must be a non-empty finite vector",
        ));
    }
    if iters == 0 || samples == 0 {
        return Err(PyValueError::new_err(
            "samples and iters must be at least 1",
        ));
    }
    let diag = diagonal.unwrap_or(matches!(
        method.method,
        gprl_control::Method::Cem | gprl_control::Method::Icem
    ));
    let mut policy = Policy::Gaussian(Gaussian::isotropic(x0, init_var, diag).map_err(ctrl_err)?);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut ws = Workspace::default();
    let (mut best_cost, mut best_x) = (f64::INFINITY, Vec::new());
    let mut mean_costs = Vec::with_capacity(iters);
    let mut failure: Option<PyErr> = None;
    for it in 0..iters {
        py.check_signals()?;
        let k = method.population(samples, it);
        let mut eval = |xs: &[f64], cs: &mut [f64]| {
            if failure.is_some() {
                cs.iter_mut().for_each(|c| *c = f64::INFINITY);
                return;
            }
            let n = xs.len() / d;
            let res = (|| -> PyResult<Vec<f64>> {
                let arr = PyArray1::from_slice(py, xs).reshape([n, d])?;
                let out = f.call1((arr,))?;
                let flat = py
                    .import("numpy")?
                    .call_method1("asarray", (out, "float64"))?
                    .call_method0("ravel")?;
                let v: Vec<f64> = flat
                    .cast::<PyArray1<f64>>()
                    .map_err(PyErr::from)?
                    .readonly()
                    .as_array()
                    .to_vec();
                if v.len() != n {
                    return Err(PyValueError::new_err(format!(
                        "the cost function returned {} values for {n} samples",
                        v.len()
                    )));
                }
                if v.iter().any(|c| c.is_nan()) {
                    return Err(PyValueError::new_err("the cost function returned NaN"));
                }
                Ok(v)
            })();
            match res {
                Ok(v) => {
                    for (j, c) in v.iter().enumerate() {
                        if *c < best_cost {
                            best_cost = *c;
                            best_x = xs[j * d..(j + 1) * d].to_vec();
                        }
                    }
                    cs.copy_from_slice(&v);
                }
                Err(e) => {
                    failure = Some(e);
                    cs.iter_mut().for_each(|c| *c = f64::INFINITY);
                }
            }
        };
        let st = iterate(
            &mut policy,
            &method,
            k,
            it,
            &mut rng,
            None,
            &mut ws,
            &mut eval,
        );
        if let Some(e) = failure.take() {
            return Err(e);
        }
        let st = st.map_err(ctrl_err)?;
        mean_costs.push(st.mean_cost);
    }
    let out = PyDict::new(py);
    out.set_item("x", policy.mean())?;
    out.set_item("best_x", best_x)?;
    out.set_item("best_cost", best_cost)?;
    out.set_item("mean_costs", mean_costs)?;
    Ok(out)
}

/// `gprl optimize` on a built-in test function: JSON `OptimizeConfig` in, JSON result out.
#[pyfunction]
fn optimize_test_function(py: Python<'_>, config: &str) -> PyResult<String> {
    let cfg: OptimizeConfig = serde_json::from_str(config).map_err(json_err)?;
    let r = py.detach(|| optimize(&cfg)).map_err(ctrl_err)?;
    serde_json::to_string(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// `gprl plan`: MPC on one of gprl's envs, all in Rust (GIL released). JSON `PlanConfig` in,
/// JSON `PlanResult` out.
#[pyfunction]
fn plan_mpc(py: Python<'_>, config: &str) -> PyResult<String> {
    let cfg: PlanConfig = serde_json::from_str(config).map_err(json_err)?;
    let r = py.detach(|| plan(&cfg)).map_err(ctrl_err)?;
    serde_json::to_string(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The default MPC configuration for `env`, `method`, `prior` as JSON (to edit and pass to
/// `plan_mpc`).
#[pyfunction]
fn default_plan_config(env: &str, method: &str, prior: &str) -> PyResult<String> {
    let m: gprl_control::Method = method.parse().map_err(ctrl_err)?;
    let p: gprl_control::priors::PriorKind =
        serde_json::from_str(&format!("\"{prior}\"")).map_err(json_err)?;
    serde_json::to_string(&PlanConfig::new(env, m, p)).map_err(json_err)
}

/// The default configuration of `method` as JSON (`MethodConfig`).
#[pyfunction]
fn default_method_config(method: &str) -> PyResult<String> {
    let m: gprl_control::Method = method.parse().map_err(ctrl_err)?;
    serde_json::to_string(&MethodConfig::new(m)).map_err(json_err)
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(minimize, m)?)?;
    m.add_function(wrap_pyfunction!(optimize_test_function, m)?)?;
    m.add_function(wrap_pyfunction!(plan_mpc, m)?)?;
    m.add_function(wrap_pyfunction!(default_plan_config, m)?)?;
    m.add_function(wrap_pyfunction!(default_method_config, m)?)?;
    Ok(())
}
