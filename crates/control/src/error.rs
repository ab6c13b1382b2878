//! Typed errors of the control crate.

use thiserror::Error;

/// Everything that can go wrong in `gprl-control`: bad configuration (caught by `validate()`),
/// numerical failures that no jitter could fix, and errors from the environments.
#[derive(Debug, Error)]
pub enum ControlError {
    /// A method name that is not one of cem, icem, mppi, ais, reps, lbps, essps.
    #[error("unknown method `{name}` (expected one of: {expected})")]
    UnknownMethod {
        name: String,
        expected: &'static str,
    },
    /// A prior name that is not known.
    #[error("unknown prior `{name}` (expected one of: {expected})")]
    UnknownPrior {
        name: String,
        expected: &'static str,
    },
    /// An unknown black-box test function.
    #[error("unknown function `{name}` (expected one of: {expected})")]
    UnknownFunction {
        name: String,
        expected: &'static str,
    },
    /// A configuration field out of its valid range.
    #[error("invalid config: {field} = {value} ({reason})")]
    InvalidConfig {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// Fewer samples than elites.
    #[error("samples K = {samples} is smaller than the elite count {elites}")]
    TooFewSamples { samples: usize, elites: usize },
    /// Shapes that do not agree.
    #[error("shape mismatch in {op}: expected {expected}, got {got}")]
    ShapeMismatch {
        op: &'static str,
        expected: usize,
        got: usize,
    },
    /// A covariance that stayed indefinite after the largest jitter.
    #[error("covariance not positive definite in {what} even with jitter {jitter:e}")]
    NotPositiveDefinite { what: &'static str, jitter: f64 },
    /// The action space is not a bounded box.
    #[error("environment `{env}` needs a bounded continuous (Box) action space")]
    UnsupportedActionSpace { env: String },
    /// Every sampled cost was non-finite.
    #[error("all {count} sampled costs were non-finite")]
    AllCostsNonFinite { count: usize },
    /// An error from the environments.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, ControlError>;
