//! `RustEnv`: one gprl environment behind a lock, the core of `gprl.envs.GprlEnv`.

use std::sync::Mutex;

use gprl_envs::{Env, Space};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert;
use super::errors::{env_err, poisoned};

/// One environment. `time_limit=True` wraps it in the registered time limit (as
/// `gprl_envs::make`); `gymnasium.make` adds its own `TimeLimit`, so the Gymnasium class
/// builds it without.
#[pyclass(module = "gprl._gprl", name = "RustEnv")]
pub(super) struct PyEnv {
    env: Mutex<Box<dyn Env>>,
    action_space: Space,
    f32_obs: bool,
}

fn info(name: &str) -> PyResult<gprl_envs::EnvInfo> {
    gprl_envs::list()
        .into_iter()
        .find(|e| e.name == name)
        .ok_or_else(|| {
            let known: Vec<String> = gprl_envs::list().into_iter().map(|e| e.name).collect();
            PyValueError::new_err(format!(
                "unknown environment '{name}' (known: {})",
                known.join(", ")
            ))
        })
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (name, time_limit = false))]
    fn new(name: &str, time_limit: bool) -> PyResult<Self> {
        let meta = info(name)?;
        let env = if time_limit {
            gprl_envs::make(name)
        } else {
            gprl_envs::make_unwrapped(name)
        }
        .map_err(env_err)?;
        Ok(Self {
            action_space: env.action_space(),
            env: Mutex::new(env),
            f32_obs: meta.gymnasium,
        })
    }

    /// Start an episode: `seed` reseeds the env's NumPy-compatible generator, `None` continues
    /// its stream. Returns the observation.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        let obs = self
            .env
            .lock()
            .map_err(poisoned)?
            .reset(seed)
            .map_err(env_err)?;
        Ok(convert::obs_array(py, &obs, self.f32_obs))
    }

    /// One step: `(obs, reward, terminated, truncated)`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, f64, bool, bool)> {
        let a = convert::action(action, &self.action_space)?;
        let s = self
            .env
            .lock()
            .map_err(poisoned)?
            .step(&a)
            .map_err(env_err)?;
        Ok((
            convert::obs_array(py, &s.obs, self.f32_obs),
            s.reward,
            s.terminated,
            s.truncated,
        ))
    }

    /// The observation space as a dict (`type`, `n` or `low` / `high`).
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.env.lock().map_err(poisoned)?.observation_space();
        convert::space_dict(py, &s)
    }

    /// The action space as a dict.
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::space_dict(py, &self.action_space)
    }

    /// Whether observations are float32 (Gymnasium's envs) rather than float64 (gprl's own).
    #[getter]
    fn float32(&self) -> bool {
        self.f32_obs
    }

    /// The current state drawn as a `(height, width, 3)` uint8 array.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let frame = self.env.lock().map_err(poisoned)?.render();
        convert::frame_array(py, frame)
    }

    /// The full physical state (what `set_state` takes).
    fn state(&self) -> PyResult<Vec<f64>> {
        Ok(self.env.lock().map_err(poisoned)?.state())
    }

    /// Set the physical state (after a reset); errors on a wrong length or a non-finite value.
    fn set_state(&self, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = convert::float_values(state, "state")?;
        convert::vector(&v)?;
        self.env
            .lock()
            .map_err(poisoned)?
            .set_state(&v)
            .map_err(env_err)
    }

    /// A full copy (state and RNG): the snapshot planners roll out.
    fn copy(&self) -> PyResult<Self> {
        let env = self.env.lock().map_err(poisoned)?.boxed_clone();
        Ok(Self {
            env: Mutex::new(env),
            action_space: self.action_space.clone(),
            f32_obs: self.f32_obs,
        })
    }

    /// Seconds per step.
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        Ok(self.env.lock().map_err(poisoned)?.dt())
    }

    /// Frames per second of an animation.
    #[getter]
    fn render_fps(&self) -> PyResult<f64> {
        Ok(self.env.lock().map_err(poisoned)?.render_fps())
    }

    /// Registered name.
    #[getter]
    fn id(&self) -> PyResult<String> {
        Ok(self.env.lock().map_err(poisoned)?.id().to_string())
    }
}

/// Every registered environment: a list of dicts (`name`, `max_episode_steps`, `dt`,
/// `gymnasium`, `float32`).
#[pyfunction]
fn env_list<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    gprl_envs::list()
        .into_iter()
        .map(|e| {
            let d = PyDict::new(py);
            d.set_item("name", &e.name)?;
            d.set_item("max_episode_steps", e.max_episode_steps)?;
            d.set_item("dt", e.dt)?;
            d.set_item("gymnasium", e.gymnasium)?;
            Ok(d)
        })
        .collect()
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_function(wrap_pyfunction!(env_list, m)?)?;
    Ok(())
}
