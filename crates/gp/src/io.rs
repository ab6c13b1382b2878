//! Loading a saved model of any kind: the `"model"` tag of its JSON text (`"exact"`, `"svgp"`,
//! `"dgp"`) picks [`ExactGp`], [`Svgp`] or [`DeepGp`], returned behind the [`GpModel`] trait.
//!
//! This module sits above the models (it imports all three); the models and [`crate::model`]
//! know nothing of it.

use crate::dgp::DeepGp;
use crate::error::{GpError, Result};
use crate::exact::ExactGp;
use crate::model::GpModel;
use crate::svgp::Svgp;

/// The `"model"` tag of a saved model's JSON text: `"exact"`, `"svgp"` or `"dgp"`.
pub fn saved_model_kind(json: &str) -> Result<String> {
    let v: serde_json::Value = serde_json::from_str(json)?;
    match v.get("model").and_then(|m| m.as_str()) {
        Some(m) => Ok(m.to_string()),
        None => Err(GpError::Serde("saved model has no \"model\" field".into())),
    }
}

/// Rebuilds any saved model ([`ExactGp`], [`Svgp`], [`DeepGp`]) from its JSON text, dispatching on the `"model"` tag.
pub fn model_from_json(json: &str) -> Result<Box<dyn GpModel>> {
    Ok(match saved_model_kind(json)?.as_str() {
        "exact" => Box::new(ExactGp::from_json(json)?),
        "svgp" => Box::new(Svgp::from_json(json)?),
        "dgp" => Box::new(DeepGp::from_json(json)?),
        other => {
            return Err(GpError::Serde(format!(
                "unknown model kind {other:?} (expected exact, svgp or dgp)"
            )))
        }
    })
}

/// Reads any saved model from `path` (see [`model_from_json`]).
pub fn load_model(path: impl AsRef<std::path::Path>) -> Result<Box<dyn GpModel>> {
    model_from_json(&std::fs::read_to_string(path)?)
}
