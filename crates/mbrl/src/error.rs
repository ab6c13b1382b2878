//! Typed errors of the model-based RL crate.

use thiserror::Error;

/// Everything that can go wrong in `gprl-mbrl`.
#[derive(Debug, Error)]
pub enum MbrlError {
    /// A configuration field out of its valid range.
    #[error("invalid config: {field} = {value} ({reason})")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Its value, formatted.
        value: String,
        /// The valid range.
        reason: &'static str,
    },
    /// An array whose length does not match.
    #[error("{what}: expected {expected} values, got {got}")]
    ShapeMismatch {
        /// What the array holds.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// An iteration (the Riccati recursion of a sampled system) that did not converge.
    #[error("{what} did not converge in {iterations} iterations")]
    NoConvergence {
        /// What was iterated.
        what: &'static str,
        /// Iterations run.
        iterations: usize,
    },
    /// A simulated trajectory that went non-finite (a gain that destabilises the true system).
    #[error("{what} diverged (non-finite state at step {step})")]
    Diverged {
        /// What diverged.
        what: &'static str,
        /// The step.
        step: usize,
    },
    /// A matrix that must be symmetric positive definite is not.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
    /// An error of the models crate.
    #[error(transparent)]
    Model(#[from] gprl_models::ModelError),
    /// An error of the control crate (planners).
    #[error(transparent)]
    Control(#[from] gprl_control::ControlError),
    /// An error of the environments crate.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
}

/// `Result` with [`MbrlError`].
pub type Result<T> = std::result::Result<T, MbrlError>;
