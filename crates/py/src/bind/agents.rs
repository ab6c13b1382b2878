//! Agents from Python: train any agent of the registry from a preset or a run file (in a worker
//! thread, GIL released, progress reported and Ctrl-C answered), evaluate a run folder, and act
//! with a reloaded agent.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use gprl_experiments::config::RunConfig;
use gprl_experiments::presets;
use gprl_experiments::results::{self, LoadedRun};
use gprl_rl::agent::Mode;
use gprl_rl::runner::{Callback, Ctx};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use super::convert;
use super::errors::poisoned;

fn exp_err(e: gprl_experiments::ExpError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The names of the built-in presets.
#[pyfunction]
fn preset_names() -> Vec<&'static str> {
    presets::list_presets()
}

/// The TOML of a preset (a run file: edit it and pass it to `train`).
#[pyfunction]
fn preset_toml(name: &str) -> PyResult<String> {
    presets::preset(name).map(str::to_string).map_err(exp_err)
}

/// Progress shared between the training thread and the Python thread.
#[derive(Default)]
struct Progress {
    episode: AtomicU64,
    step: AtomicU64,
    last_return_bits: AtomicU64,
}

struct ProgressCb<'a>(&'a Progress);

impl Callback for ProgressCb<'_> {
    fn on_step(&mut self, ctx: &Ctx<'_>) -> std::ops::ControlFlow<()> {
        self.0.step.store(ctx.step, Ordering::Relaxed);
        if let Some(rec) = ctx.finished {
            self.0.episode.store(ctx.episode + 1, Ordering::Relaxed);
            self.0
                .last_return_bits
                .store(rec.episode_return.to_bits(), Ordering::Relaxed);
        }
        std::ops::ControlFlow::Continue(())
    }
}

/// Train (and evaluate) the run file `config` (TOML), optionally overriding `seed` and
/// `episodes`; write the run folder `out` if given. `progress(episode, step, last_return)` is
/// called from this thread about every `progress_every_s` seconds while the agent trains in a
/// Rust thread. Ctrl-C stops training at the next env step, keeps the partial run (as
/// `gprl train` does) and raises `KeyboardInterrupt`. Returns the run summary as JSON.
#[pyfunction]
#[pyo3(signature = (config, seed = None, episodes = None, out = None, progress = None, progress_every_s = 0.5))]
fn train_run(
    py: Python<'_>,
    config: &str,
    seed: Option<u64>,
    episodes: Option<u64>,
    out: Option<PathBuf>,
    progress: Option<Bound<'_, PyAny>>,
    progress_every_s: f64,
) -> PyResult<String> {
    let mut cfg = RunConfig::from_toml(config).map_err(exp_err)?;
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(e) = episodes {
        cfg.episodes = e;
    }
    cfg.validate().map_err(exp_err)?;
    let every = std::time::Duration::from_secs_f64(progress_every_s.clamp(0.01, 60.0));
    let stop = AtomicBool::new(false);
    let prog = Progress::default();
    let mut interrupt: Option<PyErr> = None;
    let result = std::thread::scope(|s| -> PyResult<_> {
        let worker = s.spawn(|| {
            let mut cb = ProgressCb(&prog);
            results::train_and_eval_interruptible(&cfg, out.as_deref(), &mut [&mut cb], &stop)
        });
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(every.min(std::time::Duration::from_millis(50))));
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    interrupt = Some(e);
                    continue;
                }
                if let Some(cb) = &progress {
                    let ret = f64::from_bits(prog.last_return_bits.load(Ordering::Relaxed));
                    let r = cb.call1((
                        prog.episode.load(Ordering::Relaxed),
                        prog.step.load(Ordering::Relaxed),
                        ret,
                    ));
                    if let Err(e) = r {
                        stop.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                }
            }
        }
        worker
            .join()
            .map_err(|_| PyRuntimeError::new_err("gprl: the training thread panicked"))
    })?;
    let (summary, _) = result.map_err(exp_err)?;
    if let Some(e) = interrupt {
        // KeyboardInterrupt (the partial run is kept in `out`) or the progress callback's error
        return Err(e);
    }
    serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Evaluate the run folder `dir` for `episodes` episodes (GIL released); JSON result.
#[pyfunction]
fn eval_run(py: Python<'_>, dir: PathBuf, episodes: usize) -> PyResult<String> {
    let r = py
        .detach(|| results::eval_run(&dir, episodes))
        .map_err(exp_err)?;
    serde_json::to_string(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A trained agent reloaded from a run folder.
#[pyclass(module = "gprl._gprl", name = "RustAgent")]
struct PyAgent {
    run: Mutex<LoadedRun>,
    action_space: gprl_envs::Space,
    obs_dim: usize,
}

#[pymethods]
impl PyAgent {
    /// Load `dir` (`config.toml` + `checkpoint.json`).
    #[new]
    fn new(dir: PathBuf) -> PyResult<Self> {
        let mut run = results::load_run(&dir).map_err(exp_err)?;
        let env = run.env.env();
        let (action_space, obs_dim) = (env.action_space(), env.observation_space().dim());
        Ok(Self {
            run: Mutex::new(run),
            action_space,
            obs_dim,
        })
    }

    /// The action for a raw observation (normalised with the run's statistics here):
    /// `deterministic=True` is the evaluation policy, `False` the exploring one. An int for
    /// discrete action spaces, a float64 array otherwise.
    #[pyo3(signature = (obs, deterministic = true))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let v = convert::float_values(obs, "observation")?;
        if v.len() != self.obs_dim || v.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "observation: expected {} finite values, got {:?}",
                self.obs_dim, v
            )));
        }
        let raw = convert::vector(&v)?;
        let mut run = self.run.lock().map_err(poisoned)?;
        let o = run.agent_obs(&raw);
        let mode = if deterministic {
            Mode::Evaluate
        } else {
            Mode::Explore
        };
        let a = run
            .agent
            .act(&o, mode)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(match a {
            gprl_envs::Action::Discrete(i) => i.into_pyobject(py)?.into_any(),
            gprl_envs::Action::Continuous(v) => numpy::PyArray1::from_slice(py, &v).into_any(),
        })
    }

    /// The run's environment name.
    #[getter]
    fn env(&self) -> PyResult<String> {
        Ok(self.run.lock().map_err(poisoned)?.config.env.clone())
    }

    /// The action space as a dict.
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::space_dict(py, &self.action_space)
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(preset_toml, m)?)?;
    m.add_function(wrap_pyfunction!(train_run, m)?)?;
    m.add_function(wrap_pyfunction!(eval_run, m)?)?;
    m.add_class::<PyAgent>()?;
    Ok(())
}
