//! PETS-style probabilistic ensemble: `E` networks, each predicting a Gaussian over the state
//! difference, trained on bootstrap resamples; predictions moment-match the mixture, posterior
//! samples pick one member.
//!
//! Chua, Calandra, McAllister & Levine 2018, "Deep reinforcement learning in a handful of trials
//! using probabilistic dynamics models" (NeurIPS; code kchua/handful-of-trials), and mbrl-lib's
//! `GaussianMLP` (Pineda et al. 2021, facebookresearch/mbrl-lib):
//!
//! - **Members**: gprl-nn [`gprl_nn::Mlp`]s on standardised encoded inputs
//!   `x = [non-angle states, sin θ, cos θ, a]` ([`crate::data::Encoding`]) with `2 d_s` outputs:
//!   the mean `μ` of the standardised `Δ = s' − s` and a raw log-variance, softly bounded as in
//!   PETS, `lv = max − softplus(max − raw)`, `lv = min + softplus(lv − min)`, with learned
//!   per-output bounds `max`, `min` (initialised at 0.5 and −10).
//! - **Loss**: the Gaussian negative log-likelihood `mean_{n,o} [(μ − y)² e^{−lv} + lv]` plus
//!   `0.01 (Σ max − Σ min)` (PETS' bound penalty) and optional L2 weight decay; Adam
//!   (gprl-nn's [`gprl_nn::Adam`]) on minibatches; each member on its own bootstrap resample.
//! - **Early stopping**: a holdout split (default 10 %); training stops once no member's
//!   holdout MSE improved by more than 1 % for `patience` epochs (mbrl-lib's rule), keeping
//!   each member's best weights.
//! - **Predict**: the moment-matched mixture, `mean = (1/E) Σ_e μ_e`,
//!   `var = (1/E) Σ_e σ_e² + (1/E) Σ_e μ_e² − mean²` per output (diagonal covariance: aleatoric
//!   plus epistemic).
//! - **Sample**: one member, uniformly at random (PETS' TS∞ propagation: one member per particle
//!   for the whole rollout, hence consistent); it returns the member's **mean** — its aleatoric
//!   noise is not added, as [`DynamicsModel::sample`] asks. The mean model is the mean of the
//!   members' means.
//! - **Effective dimension**: per output, `C(X, X)` is the empirical (epistemic) covariance of
//!   the members' means across members on the inputs of the data, `C = Φ Φᵀ` with
//!   `Φ[n, e] = (μ_e(x_n) − μ̄(x_n)) / √E`, and `σ²` the mean aleatoric variance; `d̃` is
//!   computed in the rank-`E` form `Tr{ΦᵀΦ (ΦᵀΦ + σ² I)⁻¹}` (same nonzero spectrum) and summed
//!   over outputs, so `d̃ ≤ d_s (E − 1)`.

mod config;
mod file;
mod fit;
mod predict;
mod sample;
mod state;

use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub use config::EnsembleConfig;
use state::EnsembleFit;

use crate::data::Transitions;
use crate::error::{ModelError, Result};
use crate::gp_dynamics::{check_data_dims, check_predict_args};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};

/// PETS-style probabilistic ensemble; see the module docs.
#[derive(Clone, Debug)]
pub struct Ensemble {
    config: EnsembleConfig,
    fitted: Option<Arc<EnsembleFit>>,
}

impl Ensemble {
    /// An unfitted ensemble; errors if `config` is invalid ([`EnsembleConfig::validate`]).
    pub fn new(config: EnsembleConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            fitted: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnsembleConfig {
        &self.config
    }

    /// Whether [`DynamicsModel::fit`] has succeeded.
    pub fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }

    /// Member `e` as a state model (its mean; `None` before a fit or for `e ≥ E`).
    pub fn member(&self, e: usize) -> Option<BoxedStateModel> {
        let f = self.fitted.as_ref()?;
        (e < f.members.len())
            .then(|| Box::new(sample::MemberModel::new(f, Some(e))) as BoxedStateModel)
    }

    fn fitted(&self) -> Result<&Arc<EnsembleFit>> {
        self.fitted
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "ensemble" })
    }
}

impl DynamicsModel for Ensemble {
    fn name(&self) -> &'static str {
        "ensemble"
    }

    fn state_dim(&self) -> usize {
        self.config.encoding.state_dim
    }

    fn action_dim(&self) -> usize {
        self.config.encoding.action_dim
    }

    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        let (fit, summary) = fit::fit(&self.config, data, rng)?;
        self.fitted = Some(Arc::new(fit));
        Ok(summary)
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        let f = self.fitted()?;
        check_predict_args(&f.encoding, states, actions, mean, cov)?;
        predict::predict(f, states, actions, mean, cov)
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        let f = self.fitted()?;
        let e = rng.random_range(0..f.members.len());
        Ok(Box::new(sample::MemberModel::new(f, Some(e))))
    }

    fn mean_model(&self) -> Result<BoxedStateModel> {
        Ok(Box::new(sample::MemberModel::new(self.fitted()?, None)))
    }

    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        let f = self.fitted()?;
        check_data_dims(&f.encoding, data)?;
        data.validate()?;
        predict::effective_dim(f, data)
    }

    fn state_json(&self) -> Result<serde_json::Value> {
        Ensemble::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        match &self.fitted {
            None => vec![0.0; self.state_dim()],
            Some(f) => f.noise_var.clone(),
        }
    }
}
