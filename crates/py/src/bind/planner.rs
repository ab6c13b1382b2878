//! MPC on any environment from Python: a receding-horizon [`Planner`] whose rollouts are a
//! Python function of the sampled action sequences.
//!
//! The planner (the CoRL 2022 methods CEM … LBPS with their action priors and the GP time
//! shift, `gprl_control::mpc::Planner`) runs in Rust; the cost of a batch of action sequences
//! comes from a Python callable, so the dynamics can be anything Python can roll out from a saved
//! state: a MuJoCo model through `mj_getState` / `mj_setState` (`gprl.control.MPC`), a Gymnasium
//! classic-control env, a learned model.

use std::sync::Mutex;

use gprl_control::dynamics::Dynamics;
use gprl_control::mpc::{PlanConfig, Planner};
use gprl_control::ControlError;
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// A [`Dynamics`] whose `rollout_costs` calls a Python function `f(samples [K, H, d_a]) -> [K]`.
struct PyCostDynamics {
    f: Py<PyAny>,
    low: Vec<f64>,
    high: Vec<f64>,
    dt: f64,
    horizon: usize,
    /// The first Python error of a batch, re-raised by the calling method.
    failure: Mutex<Option<PyErr>>,
}

impl PyCostDynamics {
    fn costs(&self, py: Python<'_>, samples: &[f64], costs: &mut [f64]) -> PyResult<()> {
        let (k, d) = (costs.len(), self.low.len());
        let arr = PyArray1::from_slice(py, samples).reshape([k, self.horizon, d])?;
        let out = self.f.bind(py).call1((arr,))?;
        let flat = py
            .import("numpy")?
            .call_method1("asarray", (out, "float64"))?
            .call_method0("ravel")?;
        let flat = flat.cast::<PyArray1<f64>>().map_err(PyErr::from)?;
        let v = flat.readonly();
        let v = v.as_slice()?;
        if v.len() != k {
            return Err(PyValueError::new_err(format!(
                "the rollout cost function returned {} values for {k} action sequences",
                v.len()
            )));
        }
        // NaN marks a failed rollout (dropped by the solver), as on env snapshots.
        costs.copy_from_slice(v);
        Ok(())
    }
}

impl Dynamics for PyCostDynamics {
    fn name(&self) -> &str {
        "python rollout function"
    }
    fn action_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> gprl_control::Result<()> {
        Python::attach(|py| match self.costs(py, samples, costs) {
            Ok(()) => Ok(()),
            Err(e) => {
                let msg = e.to_string();
                self.failure
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .get_or_insert(e);
                Err(ControlError::InvalidConfig {
                    field: "rollout cost function",
                    value: msg,
                    reason: "raised",
                })
            }
        })
    }
}

/// Receding-horizon MPC with a Python rollout function.
///
/// `Planner(config, low, high, dt, seed=0)`: `config` is a JSON `PlanConfig` (method, prior,
/// samples, horizon, warm-start iterations, iterations per step, anneal; `env` is only a label
/// here), `low` / `high` the action box, `dt` seconds per step (the time axis of GP priors).
/// `warm_start(f)` runs the warm-start iterations at t = 0, `step(f)` one control step (time
/// shift, iterations, the action to execute). `f` takes a `[K, H, d_a]` float64 array of action
/// sequences and returns `K` costs (`−Σ rewards`; NaN for a failed rollout).
#[pyclass(module = "gprl._gprl", name = "Planner", unsendable)]
pub struct PyPlanner {
    planner: Planner,
    cfg: PlanConfig,
    low: Vec<f64>,
    high: Vec<f64>,
    dt: f64,
}

impl PyPlanner {
    fn dynamics(&self, f: &Bound<'_, PyAny>) -> PyResult<PyCostDynamics> {
        if !f.is_callable() {
            return Err(PyTypeError::new_err(
                "the rollout cost function must be callable",
            ));
        }
        Ok(PyCostDynamics {
            f: f.clone().unbind(),
            low: self.low.clone(),
            high: self.high.clone(),
            dt: self.dt,
            horizon: self.cfg.horizon,
            failure: Mutex::new(None),
        })
    }
}

fn finish<T>(dyns: &PyCostDynamics, r: gprl_control::Result<T>) -> PyResult<T> {
    if let Some(e) = dyns
        .failure
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take()
    {
        return Err(e);
    }
    r.map_err(|e| PyValueError::new_err(e.to_string()))
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (config, low, high, dt, seed = 0))]
    fn new(config: &str, low: Vec<f64>, high: Vec<f64>, dt: f64, seed: u64) -> PyResult<Self> {
        let cfg: PlanConfig = serde_json::from_str(config)
            .map_err(|e| PyValueError::new_err(format!("invalid PlanConfig JSON: {e}")))?;
        if low.is_empty() || low.len() != high.len() {
            return Err(PyValueError::new_err(format!(
                "low and high must be non-empty and of equal length (got {} and {})",
                low.len(),
                high.len()
            )));
        }
        if low
            .iter()
            .zip(&high)
            .any(|(l, h)| !(l.is_finite() && h.is_finite() && l < h))
        {
            return Err(PyValueError::new_err(
                "the action box must be finite with low < high",
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!(
                "dt must be positive, got {dt}"
            )));
        }
        if cfg.threads != 1 {
            return Err(PyValueError::new_err(
                "a Python rollout function runs on one thread: threads must be 1",
            ));
        }
        let probe = PyCostDynamics {
            f: Python::attach(|py| py.None()),
            low: low.clone(),
            high: high.clone(),
            dt,
            horizon: cfg.horizon,
            failure: Mutex::new(None),
        };
        let planner =
            Planner::new(&cfg, &probe, seed).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            planner,
            cfg,
            low,
            high,
            dt,
        })
    }

    /// Planning horizon H (steps).
    #[getter]
    fn horizon(&self) -> usize {
        self.cfg.horizon
    }

    /// Samples per iteration K.
    #[getter]
    fn samples(&self) -> usize {
        self.cfg.samples
    }

    /// The warm-start iterations at t = 0; returns each iteration's mean cost. Ctrl-C is
    /// answered between iterations.
    fn warm_start(&mut self, py: Python<'_>, f: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let dyns = self.dynamics(f)?;
        let mut out = Vec::with_capacity(self.cfg.warmstart_iters);
        for i in 0..self.cfg.warmstart_iters {
            py.check_signals()?;
            let r = self.planner.warm_start_iteration(&dyns, i);
            out.extend(finish(&dyns, r)?.map(|s| s.mean_cost));
        }
        Ok(out)
    }

    /// One control step: returns the action to execute (clipped to the box) as a float64 array.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        f: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        py.check_signals()?;
        let dyns = self.dynamics(f)?;
        let r = self.planner.step(&dyns);
        let (a, _) = finish(&dyns, r)?;
        Ok(PyArray1::from_vec(py, a))
    }
}

/// Smoothness `Sm` of an action sequence (`[n, d]` row-major, `d` per step, step `dt` seconds):
/// `gprl_control::metrics::smoothness`.
#[pyfunction]
fn smoothness(actions: Vec<f64>, d: usize, dt: f64) -> PyResult<f64> {
    if d == 0 || actions.len() % d != 0 {
        return Err(PyValueError::new_err(format!(
            "actions: {} values do not make rows of {d}",
            actions.len()
        )));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "dt must be positive, got {dt}"
        )));
    }
    Ok(gprl_control::metrics::smoothness(&actions, d, dt))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPlanner>()?;
    m.add_function(wrap_pyfunction!(smoothness, m)?)?;
    Ok(())
}
