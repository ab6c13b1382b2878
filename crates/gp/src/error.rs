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

/// The most memory a model may ask for (8 GiB): configurations and training sets whose buffers
/// would exceed it are refused with [`GpError::InvalidConfig`] before anything is allocated.
pub const MEMORY_LIMIT_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;

/// Bytes in binary units, e.g. `12.3 GiB` (the size messages of every gprl crate use it).
pub fn human_bytes(b: f64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// `" on {n} rows of {d} inputs"` for a size message, or nothing before the data is known (n = 0).
pub(crate) fn on_rows(n: usize, d: usize) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" on {n} rows of {d} inputs")
    }
}

/// `InvalidConfig` when `doubles` f64 values (estimated) exceed [`MEMORY_LIMIT_BYTES`].
pub(crate) fn check_size(what: impl FnOnce() -> String, doubles: f64) -> Result<()> {
    let bytes = 8.0 * doubles;
    if bytes.is_finite() && bytes <= MEMORY_LIMIT_BYTES {
        Ok(())
    } else {
        Err(GpError::InvalidConfig {
            what: format!(
                "{} would need about {} (limit {})",
                what(),
                human_bytes(bytes),
                human_bytes(MEMORY_LIMIT_BYTES)
            ),
        })
    }
}
