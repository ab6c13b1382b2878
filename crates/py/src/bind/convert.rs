//! numpy / Python values to gprl's actions and back, with the dtype and shape checks.

use gprl_envs::{Action, Frame, Space, Vector};
use numpy::prelude::*;
use numpy::{PyArray1, PyArrayDyn, PyUntypedArray};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyList, PyTuple};

use super::errors::env_err;

/// One action of `space` from a Python value: an integer (Python `int`, numpy integer, 0-d
/// integer array) for `Discrete`, a float array / sequence of shape `(dim,)` for `Box`.
pub(super) fn action(obj: &Bound<'_, PyAny>, space: &Space) -> PyResult<Action> {
    match space {
        Space::Discrete { .. } => {
            let i = discrete_index(obj)?;
            let a = if i < 0 {
                return Err(super::errors::InvalidActionError::new_err(format!(
                    "action {i} is outside the action space {space:?}"
                )));
            } else {
                Action::Discrete(i as usize)
            };
            space.check(&a).map_err(env_err)?;
            Ok(a)
        }
        Space::Box { low, .. } => {
            let v = float_values(obj, "action")?;
            if v.len() != low.len() {
                return Err(PyValueError::new_err(format!(
                    "action: expected shape ({},), got {} values",
                    low.len(),
                    v.len()
                )));
            }
            space.action_from_values(&v).map_err(env_err)
        }
    }
}

fn discrete_index(obj: &Bound<'_, PyAny>) -> PyResult<i64> {
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyFloat>() {
        return Err(PyTypeError::new_err(format!(
            "a discrete action must be an integer, got {}",
            obj.get_type().name()?
        )));
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let kind = a.dtype().kind();
        if kind != b'i' && kind != b'u' {
            return Err(PyTypeError::new_err(format!(
                "a discrete action must be an integer, got an array of dtype {}",
                a.dtype()
            )));
        }
        if a.len() != 1 {
            return Err(PyValueError::new_err(format!(
                "a discrete action is one integer, got an array of shape {:?}",
                a.shape()
            )));
        }
        let flat = obj.call_method0("item")?;
        return flat
            .extract::<i64>()
            .map_err(|_| PyValueError::new_err("a discrete action must fit in a 64-bit integer"));
    }
    obj.extract::<i64>().map_err(|_| {
        let name = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        PyTypeError::new_err(format!("a discrete action must be an integer, got {name}"))
    })
}

/// Float values from a 1-d float array (float32 / float64) or a list / tuple of numbers.
pub(super) fn float_values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        if a.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "{what}: expected a 1-d array, got shape {:?}",
                a.shape()
            )));
        }
        return float_array_values(obj, what);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        return obj
            .extract::<Vec<f64>>()
            .map_err(|_| PyTypeError::new_err(format!("{what}: expected a sequence of numbers")));
    }
    Err(PyTypeError::new_err(format!(
        "{what}: expected a float numpy array, got {}",
        obj.get_type().name()?
    )))
}

/// Values of a float32 / float64 array of any shape, row-major (copies only to f64).
pub(super) fn float_array_values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        let r = a.readonly();
        return Ok(match r.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => r.as_array().iter().copied().collect(),
        });
    }
    if let Ok(a) = obj.cast::<PyArrayDyn<f32>>() {
        let r = a.readonly();
        return Ok(r.as_array().iter().map(|&x| x as f64).collect());
    }
    let dtype = obj
        .cast::<PyUntypedArray>()
        .map(|a| a.dtype().to_string())
        .unwrap_or_else(|_| "?".into());
    Err(PyTypeError::new_err(format!(
        "{what}: expected dtype float32 or float64, got {dtype}"
    )))
}

/// Integer values of a 1-d integer array (any integer dtype) or a list of ints.
pub(super) fn int_values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<i64>> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let kind = a.dtype().kind();
        if kind != b'i' && kind != b'u' {
            return Err(PyTypeError::new_err(format!(
                "{what}: discrete actions must be integers, got dtype {}",
                a.dtype()
            )));
        }
        if a.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "{what}: expected shape (num_envs,), got {:?}",
                a.shape()
            )));
        }
        let as64 = obj.call_method1("astype", ("int64",))?;
        let arr = as64.cast::<PyArray1<i64>>()?;
        return Ok(arr.readonly().as_array().to_vec());
    }
    obj.extract::<Vec<i64>>()
        .map_err(|_| PyTypeError::new_err(format!("{what}: expected integers")))
}

/// An observation as a numpy array (float32 for Gymnasium's envs, float64 otherwise).
pub(super) fn obs_array<'py>(py: Python<'py>, obs: &[f64], f32_obs: bool) -> Bound<'py, PyAny> {
    if f32_obs {
        PyArray1::from_iter(py, obs.iter().map(|&x| x as f32)).into_any()
    } else {
        PyArray1::from_slice(py, obs).into_any()
    }
}

/// A frame as a `(height, width, 3)` uint8 array.
pub(super) fn frame_array<'py>(py: Python<'py>, f: Frame) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (f.height as usize, f.width as usize);
    Ok(PyArray1::from_vec(py, f.rgb).reshape([h, w, 3])?.into_any())
}

/// A space as a dict the Python layer turns into a Gymnasium space:
/// `{"type": "discrete", "n": n}` or `{"type": "box", "low": array, "high": array}`.
pub(super) fn space_dict<'py>(py: Python<'py>, s: &Space) -> PyResult<Bound<'py, PyAny>> {
    let d = pyo3::types::PyDict::new(py);
    match s {
        Space::Discrete { n } => {
            d.set_item("type", "discrete")?;
            d.set_item("n", *n)?;
        }
        Space::Box { low, high } => {
            d.set_item("type", "box")?;
            d.set_item("low", PyArray1::from_slice(py, low))?;
            d.set_item("high", PyArray1::from_slice(py, high))?;
        }
    }
    Ok(d.into_any())
}

/// A state vector from Python (checked for length by the env).
pub(super) fn vector(v: &[f64]) -> PyResult<Vector> {
    Vector::from_slice(v).map_err(env_err)
}
