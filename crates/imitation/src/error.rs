//! Typed errors of the imitation crate.

use thiserror::Error;

/// Everything that can go wrong in `gprl-imitation`: arrays of the wrong size, probabilities
/// that are not distributions, configurations out of range and demonstrations that do not fit
/// their budget.
#[derive(Debug, Error)]
pub enum ImitationError {
    /// An array whose length does not match the MDP it is used with.
    #[error("{what}: expected {expected} values, got {got}")]
    ShapeMismatch {
        /// What the array holds (e.g. `"transition [S, A, S]"`).
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A row that should be a probability distribution (non-negative, finite, summing to 1).
    #[error("{what}: row {row} is not a probability distribution (sum {sum})")]
    NotADistribution {
        /// What the rows are (e.g. `"transition"`).
        what: &'static str,
        /// The offending row (a state, or a state-action pair `s · A + a`).
        row: usize,
        /// The row's sum (NaN when it holds a negative or non-finite entry).
        sum: f64,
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
    /// Demonstrations that did not finish their episodes within the step budget (the notebook's
    /// `t_max = 5000` rows of its experience array).
    #[error("demonstrations: {episodes} of {wanted} episodes done after the step budget of {t_max} (the policy does not reach an absorbing state)")]
    DemoBudget {
        /// Episodes finished.
        episodes: usize,
        /// Episodes asked for.
        wanted: usize,
        /// The step budget.
        t_max: usize,
    },
    /// A method or setting name that is not known.
    #[error("unknown {what} `{name}` (expected one of: {expected})")]
    UnknownName {
        /// `"method"` or `"setting"`.
        what: &'static str,
        /// The name given.
        name: String,
        /// The accepted names.
        expected: String,
    },
    /// A demonstration file that cannot be read, written or used (names the file and the field,
    /// episode and step at fault).
    #[error("demonstrations {path}: {why}")]
    Demos {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// An expert that cannot act (a missing or mismatched checkpoint, a planner error).
    #[error("expert: {0}")]
    Expert(String),
    /// A network or optimiser error (shapes, divergence).
    #[error("network: {0}")]
    Network(String),
}

/// `Result` with [`ImitationError`].
pub type Result<T> = std::result::Result<T, ImitationError>;
