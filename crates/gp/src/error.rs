//! The crate's error type: one enum, data in every variant (faer style).

/// Errors returned by the `gp` crate. No function of this crate panics on user input; every
/// failure path returns one of these.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpError {
    /// A Cholesky factorisation failed even after adding the largest jitter of the ladder
    /// (see [`crate::linalg::JITTER_LADDER`]); `jitter` is the last absolute value tried.
    #[error("matrix is not positive definite (last jitter tried: {jitter:e})")]
    NotPositiveDefinite {
        /// Largest absolute jitter added to the diagonal before giving up.
        jitter: f64,
    },
    /// Operands of `op` have incompatible shapes.
    #[error("shape mismatch in {op}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// The operation that checked the shapes.
        op: &'static str,
        /// What was expected, e.g. `"[N, 3]"`.
        expected: String,
        /// What was given, e.g. `"[N, 4]"`.
        got: String,
    },
    /// A NaN or infinity where a finite number is required.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where it was found.
        what: String,
    },
    /// A configuration or specification is invalid (negative lengthscale, empty data, ...).
    #[error("invalid configuration: {what}")]
    InvalidConfig {
        /// What is wrong.
        what: String,
    },
    /// (De)serialisation failed.
    #[error("serialisation error: {0}")]
    Serde(String),
    /// Reading or writing a file failed.
    #[error("i/o error: {0}")]
    Io(String),
}

/// `Result` with [`GpError`].
pub type Result<T> = std::result::Result<T, GpError>;

impl From<serde_json::Error> for GpError {
    fn from(e: serde_json::Error) -> Self {
        GpError::Serde(e.to_string())
    }
}

impl From<std::io::Error> for GpError {
    fn from(e: std::io::Error) -> Self {
        GpError::Io(e.to_string())
    }
}

/// Returns `ShapeMismatch` unless `got == expected`.
pub(crate) fn check_dim(op: &'static str, what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(GpError::ShapeMismatch {
            op,
            expected: format!("{what} = {expected}"),
            got: format!("{what} = {got}"),
        })
    }
}

/// `NonFinite { what }` if any value is NaN or infinite.
pub(crate) fn check_finite(what: &str, v: impl IntoIterator<Item = f64>) -> Result<()> {
    if v.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(GpError::NonFinite {
            what: what.to_string(),
        })
    }
}
