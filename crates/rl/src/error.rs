//! Typed errors of the `rl` crate.

/// Everything that can go wrong in an agent, a config or a run.
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    /// A config field is out of its valid range.
    #[error("invalid config: {field} = {value}: {why}")]
    InvalidConfig {
        /// Dotted field name, e.g. `dqn.learning_rate`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What the valid range is.
        why: String,
    },
    /// An agent cannot act in this environment (e.g. continuous actions for a discrete agent).
    #[error("unsupported space for {agent}: {what}")]
    UnsupportedSpace {
        /// Agent name.
        agent: String,
        /// Which space, described.
        what: String,
    },
    /// Wrong vector length.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// Where.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Got length.
        got: usize,
    },
    /// NaN / infinity encountered (diverged training, bad observation).
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: String,
    },
    /// A statistics routine got an empty or degenerate sample.
    #[error("statistics: {what}")]
    Stats {
        /// What is wrong.
        what: String,
    },
    /// A configuration whose buffers would exceed [`gprl_gp::MEMORY_LIMIT_BYTES`] (checked before
    /// anything is allocated, instead of aborting in the allocator).
    #[error("{what} would need about {} (limit {})", gprl_gp::human_bytes(*.bytes), gprl_gp::human_bytes(*.limit))]
    TooLarge {
        /// What was sized, with the values that sized it.
        what: String,
        /// The estimated bytes.
        bytes: f64,
        /// The limit, [`gprl_gp::MEMORY_LIMIT_BYTES`].
        limit: f64,
    },
    /// A checkpoint does not match the agent it is loaded into.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// JSON (de)serialisation.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// From the environments crate.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
    /// From the Gaussian-process crate (its error, as text).
    #[error("gp: {0}")]
    Gp(String),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, RlError>;

impl RlError {
    /// Shorthand for [`RlError::InvalidConfig`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        why: impl Into<String>,
    ) -> Self {
        RlError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            why: why.into(),
        }
    }

    /// [`RlError::TooLarge`] when `bytes` exceeds [`gprl_gp::MEMORY_LIMIT_BYTES`].
    pub fn check_bytes(what: impl FnOnce() -> String, bytes: f64) -> Result<()> {
        if bytes.is_finite() && bytes <= gprl_gp::MEMORY_LIMIT_BYTES {
            Ok(())
        } else {
            Err(RlError::TooLarge {
                what: what(),
                bytes,
                limit: gprl_gp::MEMORY_LIMIT_BYTES,
            })
        }
    }
}
