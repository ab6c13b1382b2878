//! Rust errors to Python exceptions: the one place where the boundary's mapping is decided.
//!
//! Shapes and values → `ValueError`; an action outside the space → `InvalidActionError` (a
//! `ValueError`); `step` before `reset` / after the end → `ResetNeededError` (a `RuntimeError`).
//! The Python layer (`gprl/_errors.py`) re-raises the last two as subclasses of Gymnasium's
//! `InvalidAction` / `ResetNeeded` that are also `ValueError` / `RuntimeError`.

use crate::vector::VecEnvError;
use gprl_envs::EnvError;
use gprl_experiments::ExpError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _gprl,
    InvalidActionError,
    PyValueError,
    "An action outside the environment's action space."
);
pyo3::create_exception!(
    _gprl,
    ResetNeededError,
    PyRuntimeError,
    "`step` called before `reset`, or after the episode ended."
);

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InvalidActionError", py.get_type::<InvalidActionError>())?;
    m.add("ResetNeededError", py.get_type::<ResetNeededError>())?;
    Ok(())
}

/// An environment error as a Python exception.
pub(super) fn env_err(e: EnvError) -> PyErr {
    match e {
        EnvError::InvalidAction { .. } => InvalidActionError::new_err(e.to_string()),
        EnvError::NeedsReset { .. } => ResetNeededError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A vectorised-stepper error as a Python exception.
pub(super) fn vec_err(e: VecEnvError) -> PyErr {
    match &e {
        VecEnvError::Env {
            source: EnvError::InvalidAction { .. },
            ..
        } => InvalidActionError::new_err(e.to_string()),
        VecEnvError::Env {
            source: EnvError::NeedsReset { .. },
            ..
        }
        | VecEnvError::NeedsReset => ResetNeededError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// An experiments-crate error (a run, a sweep's run folder) as a Python exception, by kind: the
/// file system → `OSError`; a run that failed while running (the RL, control, GP or env crate:
/// divergence, an agent that does not fit the environment) → `RuntimeError`; everything about
/// its input (configs, JSON, presets, folders, version or id mismatches) → `ValueError`.
pub(super) fn exp_err(e: ExpError) -> PyErr {
    match &e {
        ExpError::Io { .. } => PyOSError::new_err(e.to_string()),
        ExpError::Rl(_) | ExpError::Control(_) | ExpError::Gp(_) | ExpError::Env(_) => {
            PyRuntimeError::new_err(e.to_string())
        }
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A poisoned lock (a panic inside an earlier call) as a `RuntimeError`, not a crash.
pub(super) fn poisoned<T>(_: T) -> PyErr {
    PyRuntimeError::new_err(
        "gprl: internal state poisoned by an earlier panic; recreate the object",
    )
}
