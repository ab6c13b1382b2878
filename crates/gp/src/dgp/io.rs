//! Saving and loading: the serialisable [`DeepGpState`] and its JSON text.

use serde::{Deserialize, Serialize};

use super::{DeepGp, DeepGpConfig};
use crate::error::Result;
use crate::likelihood::Gaussian;
use crate::svgp::UnitState;

impl DeepGp {
    /// The serialisable state.
    pub fn to_state(&self) -> DeepGpState {
        DeepGpState {
            model: "dgp".into(),
            config: self.config.clone(),
            layers: self
                .layers
                .iter()
                .map(|units| units.iter().map(UnitState::from_unit_ref).collect())
                .collect(),
            noise: self.noise(),
        }
    }

    /// Rebuilds a model from its state.
    pub fn from_state(st: &DeepGpState) -> Result<Self> {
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
        Self::from_layers(&st.config, layers, lik)
    }

    /// JSON of [`DeepGp::to_state`].
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_state())?)
    }

    /// Model from [`DeepGp::to_json`] text.
    pub fn from_json(s: &str) -> Result<Self> {
        let st: DeepGpState = serde_json::from_str(s)?;
        Self::from_state(&st)
    }

    /// Writes the JSON state to `path`.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        std::fs::write(path, self.to_json()?)?;
        Ok(())
    }

    /// Reads a model written by [`DeepGp::save`].
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }
}

/// Serialisable state of a [`DeepGp`] (`"model": "dgp"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeepGpState {
    /// Always `"dgp"`.
    pub model: String,
    /// Configuration.
    pub config: DeepGpConfig,
    /// Units, layer by layer.
    pub layers: Vec<Vec<UnitState>>,
    /// Likelihood noise variance.
    pub noise: f64,
}
