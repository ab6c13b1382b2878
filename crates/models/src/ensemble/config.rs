//! Settings of [`super::Ensemble`].

use gprl_nn::Activation;
use serde::{Deserialize, Serialize};

use crate::data::Encoding;
use crate::error::Result;
use crate::gp_dynamics::config_invalid as invalid;

/// Settings of the PETS-style probabilistic ensemble ([`super::Ensemble`]).
///
/// The defaults are for the small data sets of a few episodes (hundreds to a few thousand
/// transitions of a low-dimensional plant): 5 members of 3 hidden layers of 200 units (PETS
/// uses 200-wide networks for its small tasks, mbrl-lib's cart-pole config 4 × 200; the
/// paper's 3 × 500 — set `hidden = vec![500; 3]` — is for the large tasks), ELU activations
/// (gprl-nn has no SiLU / swish: its activations differentiate through their outputs, which
/// SiLU's non-monotone shape does not allow; ELU is the closest smooth one it has), 200 epochs
/// of minibatches of 32 with Adam at 1e-3, a 10 % holdout for early stopping with patience 20.
///
/// In a config file every field is optional (unknown keys are errors); the encoding is not
/// read from files — it follows from the plant ([`crate::spec::ModelSpec::build`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnsembleConfig {
    /// How `(s, a)` become network inputs and `s'` becomes the target `Δ`.
    #[serde(skip)]
    pub encoding: Encoding,
    /// Ensemble size `E` (default 5).
    pub members: usize,
    /// Hidden layer widths (default `[200, 200, 200]`).
    pub hidden: Vec<usize>,
    /// Hidden activation (default ELU).
    pub activation: Activation,
    /// Maximum training epochs (default 200).
    pub epochs: usize,
    /// Minibatch size (default 32).
    pub batch_size: usize,
    /// Adam learning rate (default 1e-3).
    pub lr: f64,
    /// L2 weight decay added to the gradient of every network parameter (default 1e-5;
    /// PETS uses 2.5e-5 … 1e-4 per layer).
    pub weight_decay: f64,
    /// Train each member on a bootstrap resample (with replacement) of the training part
    /// (default true).
    pub bootstrap: bool,
    /// Fraction of the data held out for early stopping (default 0.1; 0 trains all `epochs`).
    pub holdout_ratio: f64,
    /// Epochs without a > 1 % improvement of any member's holdout MSE before training stops
    /// (mbrl-lib's rule; default 20). The best epoch's weights are kept.
    pub patience: usize,
    /// Initial upper soft bound of the log-variance (PETS: 0.5).
    pub init_max_logvar: f64,
    /// Initial lower soft bound of the log-variance (PETS: −10).
    pub init_min_logvar: f64,
    /// Weight of the bound penalty `c (Σ max_logvar − Σ min_logvar)` (PETS: 0.01).
    pub logvar_bound_coef: f64,
}

impl Default for EnsembleConfig {
    /// The defaults with an empty encoding (set it before use).
    fn default() -> Self {
        Self::new(Encoding::default())
    }
}

impl EnsembleConfig {
    /// Defaults for `encoding` (see the type docs).
    pub fn new(encoding: Encoding) -> Self {
        Self {
            encoding,
            members: 5,
            hidden: vec![200; 3],
            activation: Activation::ELU,
            epochs: 200,
            batch_size: 32,
            lr: 1e-3,
            weight_decay: 1e-5,
            bootstrap: true,
            holdout_ratio: 0.1,
            patience: 20,
            init_max_logvar: 0.5,
            init_min_logvar: -10.0,
            logvar_bound_coef: 0.01,
        }
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        if self.encoding.state_dim == 0 {
            return Err(invalid("encoding.state_dim", "0", "must be at least 1"));
        }
        for (field, v) in [
            ("members", self.members),
            ("epochs", self.epochs),
            ("batch_size", self.batch_size),
        ] {
            if v == 0 {
                return Err(invalid(field, "0", "must be at least 1"));
            }
        }
        if self.hidden.contains(&0) {
            return Err(invalid(
                "hidden",
                &format!("{:?}", self.hidden),
                "widths must be at least 1",
            ));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(invalid("lr", &self.lr.to_string(), "must be positive"));
        }
        for (field, v) in [
            ("weight_decay", self.weight_decay),
            ("logvar_bound_coef", self.logvar_bound_coef),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(field, &v.to_string(), "must be non-negative"));
            }
        }
        if !(self.holdout_ratio.is_finite() && (0.0..0.9).contains(&self.holdout_ratio)) {
            return Err(invalid(
                "holdout_ratio",
                &self.holdout_ratio.to_string(),
                "must be in [0, 0.9)",
            ));
        }
        if !(self.init_max_logvar.is_finite()
            && self.init_min_logvar.is_finite()
            && self.init_min_logvar < self.init_max_logvar)
        {
            return Err(invalid(
                "init_min_logvar",
                &self.init_min_logvar.to_string(),
                "must be finite and below init_max_logvar",
            ));
        }
        self.activation.validate()?;
        Ok(())
    }
}
