//! Settings of [`super::GpDynamics`].

use gprl_gp::ExactGpConfig;
use serde::{Deserialize, Serialize};

use crate::data::Encoding;
use crate::error::{ModelError, Result};

/// Settings of the PILCO-style GP dynamics model ([`super::GpDynamics`]).
///
/// In a config file every field is optional (unknown keys are errors); the encoding is not
/// read from files — it follows from the plant ([`crate::spec::ModelSpec::build`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpDynamicsConfig {
    /// How `(s, a)` become GP inputs (angles as `(sin, cos)`) and `s'` becomes the target `Δ`.
    #[serde(skip)]
    pub encoding: Encoding,
    /// Most training points per GP (default 500). Above it, `fit` keeps a uniformly random
    /// subset of `max_points` transitions (drawn from the fit's `rng`, without replacement) —
    /// the "subset of data" approximation (Rasmussen & Williams 2006, §8.3.3); no sparse
    /// variational GP is used.
    pub max_points: usize,
    /// Random Fourier features per output in a posterior function sample (default 512).
    pub num_features: usize,
    /// Initial noise variance in standardised target units (default 0.01).
    pub init_noise: f64,
    /// Initial ARD lengthscale in standardised input units (default 1).
    pub init_lengthscale: f64,
    /// The marginal-likelihood fit of each output GP (gprl-gp's L-BFGS; default 200 iterations,
    /// no restarts). Its `seed` is replaced by a draw from the fit's `rng`.
    pub gp_fit: ExactGpConfig,
}

impl Default for GpDynamicsConfig {
    /// The defaults with an empty encoding (set it before use).
    fn default() -> Self {
        Self::new(Encoding::default())
    }
}

impl GpDynamicsConfig {
    /// Defaults for `encoding` (see the field docs).
    pub fn new(encoding: Encoding) -> Self {
        Self {
            encoding,
            max_points: 500,
            num_features: 512,
            init_noise: 0.01,
            init_lengthscale: 1.0,
            gp_fit: ExactGpConfig::default(),
        }
    }

    /// Checks `max_points ≥ 1`, `num_features ≥ 1`, positive finite initial values, a valid
    /// GP fit configuration and a non-empty state.
    pub fn validate(&self) -> Result<()> {
        if self.encoding.state_dim == 0 {
            return Err(invalid("encoding.state_dim", "0", "must be at least 1"));
        }
        if self.max_points == 0 {
            return Err(invalid("max_points", "0", "must be at least 1"));
        }
        if self.num_features == 0 {
            return Err(invalid("num_features", "0", "must be at least 1"));
        }
        for (field, v) in [
            ("init_noise", self.init_noise),
            ("init_lengthscale", self.init_lengthscale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    field,
                    &v.to_string(),
                    "must be positive and finite",
                ));
            }
        }
        self.gp_fit.validate()?;
        Ok(())
    }
}

pub(crate) fn invalid(field: &'static str, value: &str, reason: &'static str) -> ModelError {
    ModelError::InvalidConfig {
        field,
        value: value.to_string(),
        reason,
    }
}
