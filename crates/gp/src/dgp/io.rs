//! Saving and loading ([`crate::GpModel::to_json`] / [`crate::GpModel::from_json`]): the
//! serialisable state of a deep GP, its units in the SVGP's unit format.

use serde::{Deserialize, Serialize};

use super::{DeepGp, DeepGpConfig};
use crate::error::{GpError, Result};
use crate::likelihood::Gaussian;
use crate::svgp::io::UnitState;

/// The `"model"` tag of a deep GP's JSON.
pub(crate) const MODEL_TAG: &str = "dgp";

impl DeepGp {
    fn to_state(&self) -> DeepGpState {
        DeepGpState {
            model: MODEL_TAG.into(),
            config: self.config.clone(),
            layers: self
                .layers
                .iter()
                .map(|units| units.iter().map(UnitState::from_unit_ref).collect())
                .collect(),
            noise: self.noise(),
            noise_param: Some(self.likelihood.raw_param()),
            metadata: None,
        }
    }

    fn from_state(st: &DeepGpState) -> Result<Self> {
        if st.model != MODEL_TAG {
            return Err(GpError::Serde(format!(
                "expected \"model\": {MODEL_TAG:?}, got {:?}",
                st.model
            )));
        }
        let layers = st
            .layers
            .iter()
            .map(|units| {
                units
                    .iter()
                    .map(|u| u.to_unit())
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let mut lik = Gaussian::new(st.noise)?;
        lik.set_trainable(st.config.learn_noise);
        if let Some(t) = st.noise_param {
            lik.set_raw_param(t)?;
        }
        Self::from_layers(&st.config, layers, lik)
    }

    pub(super) fn to_json_impl(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_state())?)
    }

    pub(super) fn from_json_impl(s: &str) -> Result<Self> {
        let st: DeepGpState = serde_json::from_str(s)?;
        Self::from_state(&st)
    }
}

/// Serialisable state of a [`DeepGp`] (`"model": "dgp"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DeepGpState {
    /// Always `"dgp"`.
    model: String,
    /// Configuration.
    config: DeepGpConfig,
    /// Units, layer by layer.
    layers: Vec<Vec<UnitState>>,
    /// Likelihood noise variance.
    noise: f64,
    /// The noise's unconstrained parameter, which overrides `noise` when present (so a reload
    /// is bitwise; absent in files written before it was saved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_param: Option<f64>,
    /// Column names written by [`crate::io::save_model`] (ignored here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    metadata: Option<serde_json::Value>,
}
