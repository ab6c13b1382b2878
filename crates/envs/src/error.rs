//! Typed errors of the `envs` crate.

/// Everything that can go wrong when building or stepping an environment.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EnvError {
    /// Unknown environment name.
    #[error("unknown environment '{name}' (known: {known})")]
    UnknownEnv {
        /// The name asked for.
        name: String,
        /// The registered names, comma-separated.
        known: String,
    },
    /// A vector of the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    ShapeMismatch {
        /// What had the wrong length (e.g. `"state"`).
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// An action outside the action space.
    #[error("action {action} is outside the action space {space}")]
    InvalidAction {
        /// The action, `Debug`-formatted.
        action: String,
        /// The action space, `Debug`-formatted.
        space: String,
    },
    /// A non-finite value where a number is required.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where the value was (e.g. `"action"`).
        what: &'static str,
    },
    /// `step` before `reset` or after the episode ended.
    #[error("step called {when}: call reset first")]
    NeedsReset {
        /// When `step` was called (e.g. `"before reset"`).
        when: &'static str,
    },
    /// A bad option value.
    #[error("invalid option {name} = {value}: {why}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is wrong with it.
        why: String,
    },
    /// Reading or writing a file (e.g. a GIF) failed.
    #[error("I/O error on {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error's message.
        message: String,
    },
}

/// Result alias.
pub type Result<T> = std::result::Result<T, EnvError>;
