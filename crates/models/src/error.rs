//! Typed errors of the dynamics-model crate.

use thiserror::Error;

/// Everything that can go wrong in `gprl-models`: data of the wrong shape or with non-finite
/// entries, configurations out of range, a Laplace precision that is not positive definite, a
/// model file written for another environment.
#[derive(Debug, Error)]
pub enum ModelError {
    /// An array whose length does not match what the model expects.
    #[error("{what}: expected {expected} values, got {got}")]
    ShapeMismatch {
        /// What the array holds (e.g. `"states [N, d_s]"`).
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// Data with a NaN or infinite entry.
    #[error("{what}: entry {index} is not finite ({value})")]
    NonFinite {
        /// What the array holds.
        what: &'static str,
        /// Flat index of the first bad entry.
        index: usize,
        /// Its value.
        value: f64,
    },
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
    /// A matrix that must be symmetric positive definite (a Laplace precision, a kernel matrix)
    /// is not, even after the jitter ladder.
    #[error("{what} is not positive definite (even with jitter {jitter:e})")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
        /// The largest jitter tried.
        jitter: f64,
    },
    /// A model used before it was fitted.
    #[error("{model}: not fitted yet (call fit first)")]
    NotFitted {
        /// The model's name.
        model: &'static str,
    },
    /// A saved model or data set made for another environment or simulator.
    #[error("model file is for `{found}`, not `{expected}`")]
    WrongEnvironment {
        /// The environment the caller has.
        expected: String,
        /// The environment the file was written for.
        found: String,
    },
    /// A name that is not known (a simulator, a model kind, a parameter).
    #[error("unknown {what} `{name}` (expected one of: {expected})")]
    UnknownName {
        /// What kind of name.
        what: &'static str,
        /// The name given.
        name: String,
        /// The accepted names.
        expected: String,
    },
    /// A fit that diverged (non-finite objective).
    #[error("{model}: fit diverged ({detail})")]
    Diverged {
        /// The model's name.
        model: &'static str,
        /// What went non-finite.
        detail: String,
    },
    /// An error of the GP crate.
    #[error(transparent)]
    Gp(#[from] gprl_gp::GpError),
    /// An error of the network crate.
    #[error(transparent)]
    Nn(#[from] gprl_nn::NnError),
    /// An error of the environments crate.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
    /// A (de)serialisation error of a model file.
    #[error("model file: {0}")]
    Json(#[from] serde_json::Error),
    /// Reading or writing a model file (an existing file is never replaced).
    #[error("model file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// `Result` with [`ModelError`].
pub type Result<T> = std::result::Result<T, ModelError>;
