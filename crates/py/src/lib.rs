//! The extension module of gprl's Python package (`gprl._gprl`, built by maturin from
//! `pyproject.toml` at the repository root), and the plain-Rust core it wraps.
//!
//! - [`vector`]: N copies of an environment stepped in one call with Gymnasium 1.x's vector
//!   semantics (NEXT_STEP autoreset) — plain Rust, tested without Python.
//! - `bind` (only with the `python` feature, which maturin turns on): the PyO3 classes and
//!   functions. Errors become Python exceptions at this boundary (`ValueError`, `TypeError`, and
//!   `gprl._gprl.InvalidActionError` / `ResetNeededError` / `GpError`, which the Python layer
//!   maps onto Gymnasium's error types); no panic crosses into Python.
//!
//! The Python classes users see (`gymnasium.Env` subclasses, scikit-learn estimators) live in
//! `crates/py/python/gprl/`: a `#[pyclass]` cannot subclass a Python class, so each is a thin
//! Python class around a Rust core from here. See `docs/design/python.md`.
//!
//! ```
//! use gprl_envs::Action;
//! let mut v = _gprl::vector::VecEnv::new("CartPole-v1", 4, None)?;
//! let obs = v.reset(&[Some(0), Some(1), Some(2), Some(3)])?;
//! assert_eq!(obs.len(), 4 * 4);
//! let batch = v.step(&[Action::Discrete(1); 4])?;
//! assert_eq!(batch.rewards, vec![1.0; 4]);
//! # Ok::<(), _gprl::vector::VecEnvError>(())
//! ```
#![warn(missing_docs)]

pub mod vector;

#[cfg(feature = "python")]
mod bind;
