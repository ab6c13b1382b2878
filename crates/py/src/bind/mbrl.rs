//! Model-based agents and imitation learning from Python: a model-based run (`gprl mbrl`: a
//! Bayesian dynamics model refitted every episode, planned on by MPC with posterior sampling)
//! in a worker thread with per-episode progress and Ctrl-C, the run files of the continuous
//! imitation methods (`gprl imitate --method`), and the tabular CSIL table.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use gprl_experiments::imitation::ImitationRun;
use gprl_experiments::mbrl::{run_config, run_to_folder, MbrlAgent, MbrlRunConfig};
use gprl_experiments::presets;
use gprl_imitation::tabular::demos::DemoRng;
use gprl_imitation::tabular::{tabular_table, TabularConfig};
use gprl_mbrl::run::{EpisodeRecord, Phase};
use gprl_mbrl::PolicyModel;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{exp_err, poisoned};

/// The names of the built-in model-based presets.
#[pyfunction]
fn mbrl_preset_names() -> Vec<&'static str> {
    presets::list_mbrl_presets()
}

/// The TOML of a model-based preset (a run file: edit it and pass it to `mbrl_run`).
#[pyfunction]
fn mbrl_preset_toml(name: &str) -> PyResult<String> {
    presets::mbrl_preset(name)
        .map(str::to_string)
        .map_err(exp_err)
}

/// What the Python thread reports of one finished episode.
struct EpisodeNote {
    episode: usize,
    phase: &'static str,
    episode_return: f64,
    length: usize,
    solved: bool,
    data_size: usize,
    fit_s: f64,
    plan_s: f64,
    effective_dim: Option<f64>,
    rmse: Option<f64>,
    coverage95: Option<f64>,
}

impl EpisodeNote {
    fn of(e: &EpisodeRecord) -> Self {
        Self {
            episode: e.episode,
            phase: match e.phase {
                Phase::Random => "random",
                Phase::Model => "model",
            },
            episode_return: e.episode_return,
            length: e.length,
            solved: e.solved,
            data_size: e.data_size,
            fit_s: e.fit_seconds,
            plan_s: e.plan_seconds,
            effective_dim: e.effective_dim,
            rmse: e.model_error.as_ref().map(|m| m.rmse),
            coverage95: e.model_error.as_ref().map(|m| m.coverage95),
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("episode", self.episode)?;
        d.set_item("phase", self.phase)?;
        d.set_item("return", self.episode_return)?;
        d.set_item("length", self.length)?;
        d.set_item("solved", self.solved)?;
        d.set_item("data_size", self.data_size)?;
        d.set_item("fit_s", self.fit_s)?;
        d.set_item("plan_s", self.plan_s)?;
        d.set_item("effective_dim", self.effective_dim)?;
        d.set_item("rmse", self.rmse)?;
        d.set_item("coverage95", self.coverage95)?;
        Ok(d)
    }
}

/// Run the model-based run file `config` (TOML), optionally overriding `seed` and `episodes`
/// (model-based episodes after the random ones); write the run folder `out` if given. The run
/// goes on in a Rust thread (GIL released); `progress(dict)` is called from this thread once per
/// finished episode. Ctrl-C stops the run after the episode in progress, keeps the partial run in
/// `out` (its summary says `interrupted`) and raises `KeyboardInterrupt`. Returns the summary as
/// JSON.
#[pyfunction]
#[pyo3(signature = (config, seed = None, episodes = None, out = None, progress = None))]
fn mbrl_run(
    py: Python<'_>,
    config: &str,
    seed: Option<u64>,
    episodes: Option<usize>,
    out: Option<PathBuf>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let mut cfg = MbrlRunConfig::from_toml(config).map_err(exp_err)?;
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(e) = episodes {
        cfg.mbrl.episodes = e;
    }
    cfg.validate().map_err(exp_err)?;
    let stop = AtomicBool::new(false);
    let notes: Mutex<Vec<EpisodeNote>> = Mutex::new(Vec::new());
    let mut interrupt: Option<PyErr> = None;
    let drain = |interrupt: &mut Option<PyErr>| -> PyResult<()> {
        let batch: Vec<EpisodeNote> = std::mem::take(&mut *notes.lock().map_err(poisoned)?);
        if let (Some(cb), None) = (&progress, interrupt.as_ref()) {
            for n in batch {
                if let Err(e) = cb.call1((n.to_dict(py)?,)) {
                    stop.store(true, Ordering::Relaxed);
                    *interrupt = Some(e);
                    break;
                }
            }
        }
        Ok(())
    };
    let result = std::thread::scope(|s| -> PyResult<_> {
        let worker = s.spawn(|| {
            let mut observe = |e: &EpisodeRecord| {
                if let Ok(mut q) = notes.lock() {
                    q.push(EpisodeNote::of(e));
                }
                if stop.load(Ordering::Relaxed) {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            };
            match &out {
                Some(dir) => run_to_folder(&cfg, dir, &mut observe).map(|(o, _)| o.summary),
                None => run_config(&cfg, &mut observe).map(|o| o.summary),
            }
        });
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    interrupt = Some(e);
                    continue;
                }
            }
            drain(&mut interrupt)?;
        }
        let r = worker
            .join()
            .map_err(|_| PyRuntimeError::new_err("gprl: the model-based run's thread panicked"))?;
        drain(&mut interrupt)?;
        Ok(r)
    })?;
    let summary = result.map_err(exp_err)?;
    if let Some(e) = interrupt {
        // KeyboardInterrupt (the partial run is kept in `out`) or the progress callback's error
        return Err(e);
    }
    serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The run file (TOML) of a continuous imitation run (`gprl imitate --method`): `method` is
/// `csil`, `bc` or `iqlearn`; the demonstrations are read and checked against `env` here.
/// `train_run` trains it like any run file.
#[pyfunction]
#[pyo3(signature = (method, env, demos, seed = 0, steps = 30_000, n_demos = None, bc_steps = None,
    learning_starts = None, negative_reward = false, ent_coef = None, actor_lr = None,
    reward_lr = None))]
#[allow(clippy::too_many_arguments)]
fn imitation_run_toml(
    method: &str,
    env: &str,
    demos: PathBuf,
    seed: u64,
    steps: u64,
    n_demos: Option<usize>,
    bc_steps: Option<usize>,
    learning_starts: Option<u64>,
    negative_reward: bool,
    ent_coef: Option<f64>,
    actor_lr: Option<f64>,
    reward_lr: Option<f64>,
) -> PyResult<String> {
    let run = ImitationRun {
        n_demos,
        steps,
        bc_steps,
        learning_starts,
        negative_reward,
        ent_coef,
        actor_lr,
        reward_lr,
        ..ImitationRun::new(method, env, demos, seed)
    }
    .run_config()
    .map_err(exp_err)?;
    run.to_toml().map_err(exp_err)
}

/// The tabular CSIL experiment (`gprl imitate --tabular`): every method of the reference
/// notebook on the 10 × 10 grid world, as JSON (`table`: method → setting → return, and
/// `reference`: the notebook's values). GIL released.
#[pyfunction]
#[pyo3(signature = (seed = 0, demo_rng = "threefry"))]
fn tabular_csil(py: Python<'_>, seed: u64, demo_rng: &str) -> PyResult<String> {
    let demo_rng = match demo_rng {
        "threefry" => DemoRng::Threefry,
        "chacha8" => DemoRng::ChaCha8,
        other => {
            return Err(PyValueError::new_err(format!(
                "demo_rng: expected 'threefry' or 'chacha8', got {other:?}"
            )))
        }
    };
    let cfg = TabularConfig {
        seed,
        demo_rng,
        ..TabularConfig::default()
    };
    let table = py
        .detach(|| tabular_table(&cfg))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    serde_json::to_string(&table).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A trained model-based agent reloaded from its run folder: MPC on the model that planned the
/// run's last episode (its posterior mean, or one posterior sample).
#[pyclass(module = "gprl._gprl", name = "RustMbrlAgent")]
struct PyMbrlAgent {
    agent: Mutex<MbrlAgent>,
    state_dim: usize,
    low: Vec<f64>,
    high: Vec<f64>,
    plant: String,
}

#[pymethods]
impl PyMbrlAgent {
    /// Load `dir`; `model` is `"mean"` or `"sample"` (one posterior draw seeded by `seed`).
    #[new]
    #[pyo3(signature = (dir, model = "mean", seed = 0))]
    fn new(dir: PathBuf, model: &str, seed: u64) -> PyResult<Self> {
        let which = match model {
            "mean" => PolicyModel::Mean,
            "sample" => PolicyModel::Sample(seed),
            other => {
                return Err(PyValueError::new_err(format!(
                    "model: expected 'mean' or 'sample', got {other:?}"
                )))
            }
        };
        let agent = MbrlAgent::load(&dir, which).map_err(exp_err)?;
        let (low, high) = agent.action_bounds();
        let (low, high) = (low.to_vec(), high.to_vec());
        Ok(Self {
            state_dim: agent.state_dim(),
            plant: agent.config.plant.clone(),
            agent: Mutex::new(agent),
            low,
            high,
        })
    }

    /// Start a new episode (the planner seeded by `seed`).
    fn reset(&self, seed: u64) -> PyResult<()> {
        self.agent.lock().map_err(poisoned)?.reset(seed);
        Ok(())
    }

    /// The action (float64 array) at the plant state `state` (GIL released while planning).
    fn act<'py>(&self, py: Python<'py>, state: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let v = super::convert::float_values(state, "state")?;
        if v.len() != self.state_dim || v.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "state: expected {} finite values, got {:?}",
                self.state_dim, v
            )));
        }
        let a = py
            .detach(|| self.agent.lock().map_err(|_| ()).map(|mut g| g.act(&v)))
            .map_err(poisoned)?
            .map_err(exp_err)?;
        Ok(numpy::PyArray1::from_slice(py, &a).into_any())
    }

    /// One episode on the run's real plant from reset seed `seed`, as JSON (return, length,
    /// solved, states, actions). GIL released.
    fn run_episode(&self, py: Python<'_>, seed: u64) -> PyResult<String> {
        let ep = py
            .detach(|| {
                self.agent
                    .lock()
                    .map_err(|_| ())
                    .map(|mut g| g.run_episode(seed))
            })
            .map_err(poisoned)?
            .map_err(exp_err)?;
        serde_json::to_string(&ep).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The plant's name.
    #[getter]
    fn plant(&self) -> String {
        self.plant.clone()
    }

    /// The action bounds `(low, high)`.
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.low.clone(), self.high.clone())
    }

    /// The state dimension.
    #[getter]
    fn state_dim(&self) -> usize {
        self.state_dim
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMbrlAgent>()?;
    m.add_function(wrap_pyfunction!(mbrl_preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(mbrl_preset_toml, m)?)?;
    m.add_function(wrap_pyfunction!(mbrl_run, m)?)?;
    m.add_function(wrap_pyfunction!(imitation_run_toml, m)?)?;
    m.add_function(wrap_pyfunction!(tabular_csil, m)?)?;
    Ok(())
}
