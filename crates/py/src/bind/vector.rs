//! `RustVecEnv`: [`crate::vector::VecEnv`] for Python, one call per batch with the GIL released.

use std::sync::Mutex;

use gprl_envs::{Action, Space, Vector};
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::convert;
use super::errors::{poisoned, vec_err};
use crate::vector::VecEnv;

/// `num_envs` copies of a registered env with their time limits, NEXT_STEP autoreset.
#[pyclass(module = "gprl._gprl", name = "RustVecEnv")]
pub(super) struct PyVecEnv {
    inner: Mutex<VecEnv>,
    f32_obs: bool,
    num_envs: usize,
    obs_dim: usize,
    action_space: Space,
}

type StepOut<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

impl PyVecEnv {
    fn obs<'py>(&self, py: Python<'py>, obs: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let shape = [self.num_envs, self.obs_dim];
        Ok(if self.f32_obs {
            let v: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
            PyArray1::from_vec(py, v).reshape(shape)?.into_any()
        } else {
            PyArray1::from_vec(py, obs).reshape(shape)?.into_any()
        })
    }

    fn actions(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<Action>> {
        let n = self.num_envs;
        match &self.action_space {
            Space::Discrete { n: k } => {
                let v = convert::int_values(obj, "actions")?;
                if v.len() != n {
                    return Err(PyValueError::new_err(format!(
                        "actions: expected shape ({n},), got {} values",
                        v.len()
                    )));
                }
                v.iter()
                    .enumerate()
                    .map(|(i, &a)| {
                        if a < 0 || a as u64 >= *k as u64 {
                            Err(super::errors::InvalidActionError::new_err(format!(
                                "sub-environment {i}: action {a} is outside the action space Discrete({k})"
                            )))
                        } else {
                            Ok(Action::Discrete(a as usize))
                        }
                    })
                    .collect()
            }
            Space::Box { low, .. } => {
                let d = low.len();
                let shape_ok = obj
                    .cast::<numpy::PyUntypedArray>()
                    .map(|a| a.shape() == [n, d])
                    .unwrap_or(false);
                if !shape_ok {
                    let got = obj
                        .cast::<numpy::PyUntypedArray>()
                        .map(|a| format!("{:?}", a.shape()))
                        .unwrap_or_else(|_| "a non-array".into());
                    return Err(PyValueError::new_err(format!(
                        "actions: expected a float array of shape ({n}, {d}), got {got}"
                    )));
                }
                let v = convert::float_array_values(obj, "actions")?;
                let mut out = Vec::with_capacity(n);
                for (i, row) in v.chunks(d).enumerate() {
                    if row.iter().any(|x| !x.is_finite()) {
                        return Err(PyValueError::new_err(format!(
                            "actions: non-finite value for sub-environment {i}"
                        )));
                    }
                    out.push(Action::Continuous(
                        Vector::from_slice(row).map_err(super::errors::env_err)?,
                    ));
                }
                Ok(out)
            }
        }
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (name, num_envs, max_episode_steps = None))]
    fn new(name: &str, num_envs: usize, max_episode_steps: Option<usize>) -> PyResult<Self> {
        let v = VecEnv::new(name, num_envs, max_episode_steps).map_err(vec_err)?;
        let f32_obs = gprl_envs::list()
            .iter()
            .find(|e| e.name == name)
            .map(|e| e.gymnasium)
            .unwrap_or(true);
        Ok(Self {
            num_envs: v.num_envs(),
            obs_dim: v.obs_dim(),
            action_space: v.action_space().clone(),
            inner: Mutex::new(v),
            f32_obs,
        })
    }

    /// Reset every copy; `seeds[i]` (or `None`) per copy. Returns observations `[N, D]`.
    fn reset<'py>(&self, py: Python<'py>, seeds: Vec<Option<u64>>) -> PyResult<Bound<'py, PyAny>> {
        let obs = py
            .detach(|| {
                self.inner
                    .lock()
                    .map(|mut v| v.reset(&seeds))
                    .map_err(|_| ())
            })
            .map_err(poisoned)?
            .map_err(vec_err)?;
        self.obs(py, obs)
    }

    /// Step every copy: `(obs [N, D], rewards [N] float64, terminated [N] bool, truncated [N] bool)`.
    fn step<'py>(&self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<StepOut<'py>> {
        let acts = self.actions(actions)?;
        let b = py
            .detach(|| self.inner.lock().map(|mut v| v.step(&acts)).map_err(|_| ()))
            .map_err(poisoned)?
            .map_err(vec_err)?;
        Ok((
            self.obs(py, b.obs)?,
            PyArray1::from_vec(py, b.rewards).into_any(),
            PyArray1::from_vec(py, b.terminated).into_any(),
            PyArray1::from_vec(py, b.truncated).into_any(),
        ))
    }

    /// One frame per copy, each `(height, width, 3)` uint8.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let frames: Vec<_> = {
            let v = self.inner.lock().map_err(poisoned)?;
            v.envs().iter().map(|e| e.render()).collect()
        };
        frames
            .into_iter()
            .map(|f| convert::frame_array(py, f))
            .collect()
    }

    /// Number of copies.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVecEnv>()?;
    Ok(())
}
