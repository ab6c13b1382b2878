//! The seam every dynamics model implements: fit, predictive mean and covariance, posterior
//! function samples, the certainty-equivalent mean model, and the effective dimension.
//!
//! A model predicts the next state `s'` of a batch of `(s, a)` (internally as a state
//! difference, see [`crate::data`]); what the planners consume is a
//! [`gprl_control::dynamics::StateModel`], so a posterior sample ([`DynamicsModel::sample`]) or
//! the mean model ([`DynamicsModel::mean_model`]) plugs straight into
//! [`gprl_control::dynamics::VectorDynamics`] and the control crate's planners.

use gprl_control::dynamics::StateModel;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::Transitions;
use crate::error::Result;

/// A state model a planner can own: a posterior sample or the mean model.
pub type BoxedStateModel = Box<dyn StateModel + Send>;

/// What a fit reports.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FitSummary {
    /// Final value of the objective the fit minimised (negative log marginal likelihood, negative
    /// ELBO, negative log posterior, …; per data point where the model says so).
    pub objective: f64,
    /// Optimiser iterations (or epochs) run.
    pub iterations: usize,
    /// Wall seconds.
    pub seconds: f64,
}

/// A Bayesian (or point) dynamics model `q(s' | s, a)`.
///
/// Layouts are row-major: `states [K, d_s]`, `actions [K, d_a]`, `mean [K, d_s]`,
/// `cov [K, d_s, d_s]` (the predictive covariance of `s'` at each point, aleatoric noise
/// included).
pub trait DynamicsModel: Send + Sync {
    /// Short name (`"sim2gp"`, `"nlm"`, `"gp"`, `"ensemble"`, `"nominal"`, …).
    fn name(&self) -> &'static str;
    /// State dimension `d_s`.
    fn state_dim(&self) -> usize;
    /// Action dimension `d_a`.
    fn action_dim(&self) -> usize;
    /// Fit to `data` (all of it: PSRL refits on the growing data set). `rng` drives any
    /// randomness of the fit (initialisation, minibatches), so the same seed gives the same model.
    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary>;
    /// Predictive mean and per-point covariance of `s'`.
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()>;
    /// One posterior function sample, consistent across a rollout (one parameter / weight draw,
    /// or one pathwise / random-feature function for a GP): calling it twice on the same input
    /// gives the same output. Aleatoric noise is not added.
    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel>;
    /// The posterior mean function (certainty-equivalent control).
    fn mean_model(&self) -> Result<BoxedStateModel>;
    /// The effective dimension `d̃ = Tr{(C(X, X) + σ² I)⁻¹ C(X, X)}` of the model's posterior
    /// (or, where stated, prior) function covariance `C` on the inputs of `data`, summed over
    /// output dimensions where the outputs are independent.
    fn effective_dim(&self, data: &Transitions) -> Result<f64>;
    /// Aleatoric noise variance per output dimension (`d_s` entries).
    fn noise_var(&self) -> Vec<f64>;
    /// The fitted state for a model file ([`crate::file`]); `null` before the first fit. Every
    /// model of [`crate::spec::ModelSpec`] has one; by default (models defined elsewhere) it is
    /// an error.
    fn state_json(&self) -> Result<serde_json::Value> {
        Err(crate::ModelError::InvalidConfig {
            field: "model",
            value: self.name().to_string(),
            reason: "this model has no model-file state",
        })
    }
}
