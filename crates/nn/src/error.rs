//! Typed errors of the network crate.

/// Everything that can go wrong when a caller passes the network inputs of the wrong shape or
/// an invalid configuration. The crate never panics on user input; it returns one of these.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NnError {
    /// A slice has the wrong length.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Got length.
        got: usize,
    },
    /// A configuration value is out of range (zero width, negative gain, ...).
    #[error("invalid {what}: {why}")]
    Invalid {
        /// Which value.
        what: &'static str,
        /// Why it is invalid.
        why: String,
    },
    /// A backward pass was called on a cache that holds no matching forward pass.
    #[error("no forward pass of this network in the cache (call forward first)")]
    NoForward,
}

/// `Result` with [`NnError`].
pub type Result<T> = std::result::Result<T, NnError>;

/// `Err(ShapeMismatch)` unless `got == expected`.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(NnError::ShapeMismatch {
            what,
            expected,
            got,
        })
    }
}
