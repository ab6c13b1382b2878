//! Typed errors of the control crate.

use thiserror::Error;

/// Everything that can go wrong in `gprl-control`: bad configuration (caught by `validate()`),
/// numerical failures that no jitter could fix, and errors from the environments.
#[derive(Debug, Error)]
pub enum ControlError {
    /// A method name that is not one of cem, icem, mppi, ais, reps, lbps, essps.
    #[error("unknown method `{name}` (expected one of: {expected})")]
    UnknownMethod {
        /// The name given.
        name: String,
        /// The accepted names.
        expected: &'static str,
    },
    /// A prior name that is not known.
    #[error("unknown prior `{name}` (expected one of: {expected})")]
    UnknownPrior {
        /// The name given.
        name: String,
        /// The accepted names.
        expected: &'static str,
    },
    /// An unknown black-box test function.
    #[error("unknown function `{name}` (expected one of: {expected})")]
    UnknownFunction {
        /// The name given.
        name: String,
        /// The accepted names.
        expected: &'static str,
    },
    /// A configuration field out of its valid range.
    #[error("invalid config: {field} = {value} ({reason})")]
    InvalidConfig {
        /// The field (or what it configures).
        field: &'static str,
        /// Its value, formatted.
        value: String,
        /// The valid range.
        reason: &'static str,
    },
    /// A configuration whose buffers would exceed [`gprl_gp::MEMORY_LIMIT_BYTES`] (checked by
    /// `validate()` before anything is allocated).
    #[error("{what} would need about {} (limit {})", gprl_gp::human_bytes(*.bytes), gprl_gp::human_bytes(*.limit))]
    TooLarge {
        /// What was sized, with the values that sized it.
        what: String,
        /// The estimated bytes.
        bytes: f64,
        /// The limit, [`gprl_gp::MEMORY_LIMIT_BYTES`].
        limit: f64,
    },
    /// Fewer samples than elites.
    #[error("samples K = {samples} is smaller than the elite count {elites}")]
    TooFewSamples {
        /// Samples per iteration K.
        samples: usize,
        /// Elite count.
        elites: usize,
    },
    /// Shapes that do not agree.
    #[error("shape mismatch in {op}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// The operation or argument.
        op: &'static str,
        /// The length it needs.
        expected: usize,
        /// The length it got.
        got: usize,
    },
    /// A covariance that stayed indefinite after the largest jitter.
    #[error("covariance not positive definite in {what} even with jitter {jitter:e}")]
    NotPositiveDefinite {
        /// The matrix.
        what: &'static str,
        /// The largest jitter tried.
        jitter: f64,
    },
    /// A matrix passed to a factorisation held NaN or infinite entries.
    #[error("non-finite entries in {what}")]
    NonFinite {
        /// The matrix.
        what: &'static str,
    },
    /// The action space is not a bounded box (an env's, or a [`crate::dynamics::Dynamics`]
    /// model's action bounds).
    #[error("environment `{env}` needs a bounded continuous (Box) action space")]
    UnsupportedActionSpace {
        /// The environment (or model) name.
        env: String,
    },
    /// A sequence of seeds `first, first + 1, …` (one per episode or seed) that would pass
    /// `u64::MAX` ([`crate::seed_sequence`]): seeds never wrap around.
    #[error("{what}: {count} seeds from {first} would pass the largest seed {} (u64::MAX); the first seed can be at most {}", u64::MAX, u64::MAX - (*.count - 1))]
    SeedOverflow {
        /// What the seeds are for, with its option (`"--seeds (optimize)"`, `"episodes"`).
        what: &'static str,
        /// The first seed.
        first: u64,
        /// How many seeds (at least 2).
        count: u64,
    },
    /// Every sampled cost was non-finite.
    #[error("all {count} sampled costs were non-finite")]
    AllCostsNonFinite {
        /// The number of samples.
        count: usize,
    },
    /// An error from the environments.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
}

impl ControlError {
    /// The error of a failed factorisation of `what` (through `gprl_gp::linalg`):
    /// [`ControlError::NotPositiveDefinite`] with the largest absolute jitter tried, or
    /// [`ControlError::NonFinite`].
    pub(crate) fn factor(what: &'static str) -> impl Fn(gprl_gp::GpError) -> ControlError {
        move |e| match e {
            gprl_gp::GpError::NotPositiveDefinite { jitter } => {
                ControlError::NotPositiveDefinite { what, jitter }
            }
            _ => ControlError::NonFinite { what },
        }
    }
}

/// Result alias.
pub type Result<T> = std::result::Result<T, ControlError>;
