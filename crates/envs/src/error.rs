//! Typed errors of the `envs` crate.

/// Everything that can go wrong when building or stepping an environment.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EnvError {
    /// Unknown environment name.
    #[error("unknown environment '{name}' (known: {known})")]
    UnknownEnv { name: String, known: String },
    /// A vector of the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    ShapeMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An action outside the action space.
    #[error("action {action} is outside the action space {space}")]
    InvalidAction { action: String, space: String },
    /// A non-finite value where a number is required.
    #[error("non-finite value in {what}")]
    NonFinite { what: &'static str },
    /// `step` before `reset` or after the episode ended.
    #[error("step called {when}: call reset first")]
    NeedsReset { when: &'static str },
    /// A bad option value.
    #[error("invalid option {name} = {value}: {why}")]
    InvalidOption {
        name: &'static str,
        value: String,
        why: String,
    },
    /// Reading or writing a file (e.g. a GIF) failed.
    #[error("I/O error on {path}: {message}")]
    Io { path: String, message: String },
}

/// Result alias.
pub type Result<T> = std::result::Result<T, EnvError>;
