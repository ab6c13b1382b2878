//! Configuration of the neural linear model ([`NlmConfig`]) and of its function-space
//! variational fit ([`FsviConfig`]).

use gprl_nn::Activation;
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// Hyperparameters of [`super::NeuralLinear`]. Units: "standardised" means the scale after the
/// model's own input / target standardisation (each encoded input and each `Δ` entry to zero
/// mean, unit variance on the training data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NlmConfig {
    /// Widths of the hidden layers of the feature network (default `[64, 64]`). The last hidden
    /// layer's output plus a constant 1 are the features: `P = hidden.last() + 1`.
    pub hidden: Vec<usize>,
    /// Activation of every hidden layer (default tanh; ELU and ReLU also work).
    pub activation: Activation,
    /// Adam step size for the network weights and `log α`, `log β` (default 3e-3).
    pub lr: f64,
    /// Full-batch (or minibatch) Adam steps of the marginal-likelihood fit (default 1000).
    pub iterations: usize,
    /// Minibatch size; 0 (default) or `≥ N` means full batch. A minibatch step maximises the
    /// minibatch's own exact marginal likelihood (a biased but common stochastic surrogate).
    pub batch_size: usize,
    /// Initial prior weight variance `α⁻¹` (standardised units, default 1.0).
    pub init_prior_var: f64,
    /// Initial noise variance `β⁻¹` (standardised units, default 0.1).
    pub init_noise_var: f64,
    /// Lower bound on the noise variance `β⁻¹` (standardised units, default 1e-6): `log β` is
    /// clamped after every step.
    pub min_noise_var: f64,
    /// Lower bound on the prior variance `α⁻¹` (standardised units, default 1e-6).
    pub min_prior_var: f64,
    /// One `α` shared by all output dimensions (default false: one `α_j` per output). `β_j` is
    /// always per output.
    pub shared_alpha: bool,
}

impl Default for NlmConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            lr: 3e-3,
            iterations: 1000,
            batch_size: 0,
            init_prior_var: 1.0,
            init_noise_var: 0.1,
            min_noise_var: 1e-6,
            min_prior_var: 1e-6,
            shared_alpha: false,
        }
    }
}

fn bad(field: &'static str, value: impl ToString, reason: &'static str) -> ModelError {
    ModelError::InvalidConfig {
        field,
        value: value.to_string(),
        reason,
    }
}

fn positive(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be finite and > 0"))
    }
}

impl NlmConfig {
    /// Typed error on a field out of range.
    pub fn validate(&self) -> Result<()> {
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return Err(bad(
                "hidden",
                format!("{:?}", self.hidden),
                "at least one hidden layer, every width > 0",
            ));
        }
        if self.iterations == 0 {
            return Err(bad("iterations", 0, "must be >= 1"));
        }
        self.activation
            .validate()
            .map_err(|_| bad("activation", format!("{:?}", self.activation), "invalid"))?;
        positive("lr", self.lr)?;
        positive("init_prior_var", self.init_prior_var)?;
        positive("init_noise_var", self.init_noise_var)?;
        positive("min_noise_var", self.min_noise_var)?;
        positive("min_prior_var", self.min_prior_var)?;
        Ok(())
    }

    /// Number of features `P` (last hidden width + 1 for the bias feature).
    pub fn num_features(&self) -> usize {
        self.hidden.last().copied().unwrap_or(0) + 1
    }
}

/// Hyperparameters of the function-space variational fit ([`super::FsviNeuralLinear`]).
///
/// Measurement points `X_m` are `(s, a)` rows (raw states, not encoded): `measurement_uniform`
/// points uniform in the box `[measurement_low, measurement_high]` (`d_s + d_a` entries each)
/// plus `measurement_data` rows drawn from the data, fresh every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FsviConfig {
    /// Feature network, optimiser and initial noise (its `init_prior_var`, `min_prior_var` and
    /// `shared_alpha` are unused: the prior is the function-space one).
    pub nlm: NlmConfig,
    /// Lower corner of the measurement box (`d_s + d_a` entries).
    pub measurement_low: Vec<f64>,
    /// Upper corner of the measurement box (`d_s + d_a` entries).
    pub measurement_high: Vec<f64>,
    /// Uniform measurement points per step (default 32).
    pub measurement_uniform: usize,
    /// Data inputs added to the measurement points per step (default 16, capped at `N`).
    pub measurement_data: usize,
    /// Jitter `τ` added to both `M × M` covariances of the KL (standardised units, default
    /// 1e-3): `q(f_Xm)` has rank `≤ P`, so without it the KL is infinite when `M > P`.
    pub kl_jitter: f64,
    /// Weight of the KL term (default 1.0; the ELBO proper).
    pub kl_weight: f64,
    /// Initial standard deviation of `q(w)` (the diagonal of `L`, standardised, default 0.1).
    pub init_weight_std: f64,
}

impl Default for FsviConfig {
    fn default() -> Self {
        Self {
            nlm: NlmConfig::default(),
            measurement_low: Vec::new(),
            measurement_high: Vec::new(),
            measurement_uniform: 32,
            measurement_data: 16,
            kl_jitter: 1e-3,
            kl_weight: 1.0,
            init_weight_std: 0.1,
        }
    }
}

impl FsviConfig {
    /// Typed error on a field out of range; `input_dim = d_s + d_a`.
    pub fn validate(&self, input_dim: usize) -> Result<()> {
        self.nlm.validate()?;
        if self.measurement_low.len() != input_dim || self.measurement_high.len() != input_dim {
            return Err(ModelError::ShapeMismatch {
                what: "measurement box [d_s + d_a]",
                expected: input_dim,
                got: self.measurement_low.len().min(self.measurement_high.len()),
            });
        }
        for (lo, hi) in self.measurement_low.iter().zip(&self.measurement_high) {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(bad(
                    "measurement_low/high",
                    format!("[{lo}, {hi}]"),
                    "finite with low <= high",
                ));
            }
        }
        if self.measurement_uniform + self.measurement_data == 0 {
            return Err(bad("measurement_uniform", 0, "need at least one point"));
        }
        positive("kl_jitter", self.kl_jitter)?;
        positive("init_weight_std", self.init_weight_std)?;
        if !(self.kl_weight.is_finite() && self.kl_weight >= 0.0) {
            return Err(bad("kl_weight", self.kl_weight, "must be finite and >= 0"));
        }
        Ok(())
    }
}

/// A function-space fit as a run file gives it ([`super::FsviNeuralLinear`], Sun et al. 2019;
/// Rudner et al. 2022): the measurement box and KL settings, and the scale of an SE-ARD prior
/// built from the data at each fit. For the residual model (`sim2gp-fsvi`) the KL term holds the
/// residual near a zero-mean prior with the residual's variance at measurement points spread
/// over the whole state-action box, so that away from the data the model falls back to SIM2GP
/// with honest uncertainty instead of extrapolating the network; the standalone `nlm-fsvi`
/// uses the same settings with an SE-ARD or a SIM2GP prior on `Δ`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FsviSpec {
    /// Lower corner of the measurement box of raw `(s, a)` (`d_s + d_a` entries); empty (the
    /// default) in a run file: `gprl mbrl` fills in the plant's state box and action bounds.
    pub measurement_low: Vec<f64>,
    /// Upper corner of the measurement box.
    pub measurement_high: Vec<f64>,
    /// Uniform measurement points per step (default 32).
    pub measurement_uniform: usize,
    /// Data inputs added to the measurement points per step (default 16).
    pub measurement_data: usize,
    /// Jitter of the KL's covariances (standardised units, default 1e-3).
    pub kl_jitter: f64,
    /// Weight of the KL term (default 1).
    pub kl_weight: f64,
    /// Initial standard deviation of `q(w)` (default 0.1).
    pub init_weight_std: f64,
    /// Prior lengthscale of each input as a fraction of the box's width (default 0.25).
    pub lengthscale_fraction: f64,
    /// Prior variance of each output as a multiple of the variance of the fitted targets on the
    /// training data (SIM2GP's residual, or `Δ`; default 1; the SIM2GP prior's covariance is
    /// scaled by it too).
    pub variance_scale: f64,
}

impl Default for FsviSpec {
    fn default() -> Self {
        let f = FsviConfig::default();
        Self {
            measurement_low: Vec::new(),
            measurement_high: Vec::new(),
            measurement_uniform: f.measurement_uniform,
            measurement_data: f.measurement_data,
            kl_jitter: f.kl_jitter,
            kl_weight: f.kl_weight,
            init_weight_std: f.init_weight_std,
            lengthscale_fraction: 0.25,
            variance_scale: 1.0,
        }
    }
}

impl FsviSpec {
    /// The FSVI configuration with `nlm`'s network and optimiser.
    pub fn fsvi_config(&self, nlm: &NlmConfig) -> FsviConfig {
        FsviConfig {
            nlm: nlm.clone(),
            measurement_low: self.measurement_low.clone(),
            measurement_high: self.measurement_high.clone(),
            measurement_uniform: self.measurement_uniform,
            measurement_data: self.measurement_data,
            kl_jitter: self.kl_jitter,
            kl_weight: self.kl_weight,
            init_weight_std: self.init_weight_std,
        }
    }

    /// The box is set (`gprl mbrl` sets it from the plant when a run file leaves it empty).
    pub fn has_box(&self) -> bool {
        !self.measurement_low.is_empty() || !self.measurement_high.is_empty()
    }

    /// Check the settings (the box only when it is set).
    pub fn validate(&self, nlm: &NlmConfig) -> Result<()> {
        for (field, v) in [
            ("fsvi.lengthscale_fraction", self.lengthscale_fraction),
            ("fsvi.variance_scale", self.variance_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ModelError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be positive and finite",
                });
            }
        }
        if self.has_box() {
            let dim = self.measurement_low.len();
            self.fsvi_config(nlm).validate(dim)?;
            crate::data::check_len("fsvi.measurement_high", dim, self.measurement_high.len())?;
        } else {
            let mut c = self.fsvi_config(nlm);
            c.measurement_low = vec![0.0];
            c.measurement_high = vec![1.0];
            c.validate(1)?;
        }
        Ok(())
    }
}
