//! Model files of any kind: the `"model"` tag of a saved model's JSON (`"exact"`, `"svgp"`,
//! `"dgp"`) picks [`ExactGp`], [`Svgp`] or [`DeepGp`], returned behind the [`GpModel`] trait,
//! with the optional [`ModelMetadata`] (the data's column names) that [`save_model`] adds.
//!
//! One file format: the model's own JSON ([`GpModel::to_json`]), plus, when saved with
//! metadata, a top-level `"metadata"` object that the models themselves ignore. Files written
//! by the CLI before this format (`"format": "gprl-cli/gp-model/v1"`, the model's JSON under
//! `"state"` beside `"inputs"` and `"target"`) still load, their columns as the metadata.
//!
//! This module sits above the models (it imports all three); the models and [`crate::model`]
//! know nothing of it.
//!
//! ```
//! use gprl_gp::io::{load_model_with_metadata, save_model, ModelMetadata};
//! use gprl_gp::exact::{ExactGp, ExactGpSpec};
//! use gprl_gp::GpModel;
//! # fn main() -> gprl_gp::Result<()> {
//! let x = faer::Mat::from_fn(5, 1, |i, _| i as f64);
//! let y = [0.0, 1.0, 0.5, -0.2, 0.3];
//! let gp = ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(1, 0.1))?;
//! let meta = ModelMetadata { inputs: vec!["t".into()], target: Some("level".into()) };
//! let path = std::env::temp_dir().join(format!("gprl-io-doc-{}.json", std::process::id()));
//! save_model(&path, &gp, Some(&meta))?;
//! let saved = load_model_with_metadata(&path)?;
//! assert_eq!(saved.model.kind(), "exact");
//! assert_eq!(saved.metadata, Some(meta));
//! assert_eq!(saved.model.predict_f(x.as_ref())?, gp.predict_f(x.as_ref())?);
//! # std::fs::remove_file(&path).ok();
//! # Ok(())
//! # }
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::dgp::DeepGp;
use crate::error::{GpError, Result};
use crate::exact::ExactGp;
use crate::model::{in_file, io_error, read_model_file, GpModel};
use crate::svgp::Svgp;

/// The format string of the files the CLI wrote before models carried their own metadata.
pub const LEGACY_CLI_FORMAT: &str = "gprl-cli/gp-model/v1";

/// What a model file may say about the data it was fitted to.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMetadata {
    /// Names of the input columns, in the order of the model's inputs (empty: not recorded).
    #[serde(default)]
    pub inputs: Vec<String>,
    /// Name of the target column, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
}

/// A model read from a file with its metadata ([`load_model_with_metadata`]).
pub struct SavedModel {
    /// The model.
    pub model: Box<dyn GpModel>,
    /// Its metadata, if the file has any.
    pub metadata: Option<ModelMetadata>,
}

impl std::fmt::Debug for SavedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SavedModel")
            .field("model", &self.model.kind())
            .field("metadata", &self.metadata)
            .finish()
    }
}

/// The model's own JSON value and the metadata of a model file's text (a current file, or a
/// legacy CLI file).
fn split(json: &str) -> Result<(serde_json::Value, Option<ModelMetadata>)> {
    let mut v: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| GpError::Serde(format!("not a gprl model file (not JSON: {e})")))?;
    let Some(obj) = v.as_object_mut() else {
        return Err(GpError::Serde(
            "not a gprl model file (not a JSON object)".into(),
        ));
    };
    if let Some(format) = obj.get("format") {
        if format.as_str() != Some(LEGACY_CLI_FORMAT) {
            return Err(GpError::Serde(format!(
                "unknown model file format {format} (this version reads gprl model JSON, tagged \
                 by \"model\", and the CLI's older {LEGACY_CLI_FORMAT:?})"
            )));
        }
        let legacy: LegacyCliFile = serde_json::from_value(v)
            .map_err(|e| GpError::Serde(format!("{LEGACY_CLI_FORMAT} file: {e}")))?;
        let meta = ModelMetadata {
            inputs: legacy.inputs,
            target: Some(legacy.target),
        };
        return Ok((legacy.state, Some(meta)));
    }
    let meta = match obj.get("metadata") {
        None | Some(serde_json::Value::Null) => None,
        Some(m) => Some(
            serde_json::from_value(m.clone())
                .map_err(|e| GpError::Serde(format!("metadata: {e}")))?,
        ),
    };
    Ok((v, meta))
}

/// A model file written by the CLI before models carried their metadata.
#[derive(Deserialize)]
struct LegacyCliFile {
    inputs: Vec<String>,
    target: String,
    state: serde_json::Value,
}

/// The `"model"` tag of a model's JSON value.
fn kind_of(v: &serde_json::Value) -> Result<String> {
    match v.get("model").and_then(|m| m.as_str()) {
        Some(m) => Ok(m.to_string()),
        None => Err(GpError::Serde("saved model has no \"model\" field".into())),
    }
}

/// The `"model"` tag of a saved model's JSON text: `"exact"`, `"svgp"` or `"dgp"` (also for a
/// legacy CLI file).
pub fn saved_model_kind(json: &str) -> Result<String> {
    kind_of(&split(json)?.0)
}

fn from_value(v: &serde_json::Value) -> Result<Box<dyn GpModel>> {
    let text = v.to_string();
    Ok(match kind_of(v)?.as_str() {
        "exact" => Box::new(ExactGp::from_json(&text)?),
        "svgp" => Box::new(Svgp::from_json(&text)?),
        "dgp" => Box::new(DeepGp::from_json(&text)?),
        other => {
            return Err(GpError::Serde(format!(
                "unknown model kind {other:?} (expected exact, svgp or dgp)"
            )))
        }
    })
}

/// Rebuilds any saved model ([`ExactGp`], [`Svgp`], [`DeepGp`]) from its JSON text,
/// dispatching on the `"model"` tag; the metadata, if any, is dropped.
pub fn model_from_json(json: &str) -> Result<Box<dyn GpModel>> {
    Ok(model_from_json_with_metadata(json)?.model)
}

/// [`model_from_json`] keeping the file's metadata.
pub fn model_from_json_with_metadata(json: &str) -> Result<SavedModel> {
    let (v, metadata) = split(json)?;
    Ok(SavedModel {
        model: from_value(&v)?,
        metadata,
    })
}

/// The JSON text of `model` ([`GpModel::to_json`]) with `metadata`, if given, as its
/// top-level `"metadata"` object.
pub fn model_to_json(model: &dyn GpModel, metadata: Option<&ModelMetadata>) -> Result<String> {
    let json = model.to_json()?;
    let Some(meta) = metadata else {
        return Ok(json);
    };
    let mut v: serde_json::Value = serde_json::from_str(&json)?;
    match v.as_object_mut() {
        Some(obj) => {
            obj.insert("metadata".into(), serde_json::to_value(meta)?);
        }
        None => return Err(GpError::Serde("a model's JSON is an object".into())),
    }
    Ok(v.to_string())
}

/// Writes [`model_to_json`] to `path` (errors name the path).
pub fn save_model(
    path: impl AsRef<Path>,
    model: &dyn GpModel,
    metadata: Option<&ModelMetadata>,
) -> Result<()> {
    let path = path.as_ref();
    let json = model_to_json(model, metadata)?;
    std::fs::write(path, json).map_err(|e| io_error(path, e))
}

/// Reads any saved model from `path` (see [`model_from_json`]; errors name the path).
pub fn load_model(path: impl AsRef<Path>) -> Result<Box<dyn GpModel>> {
    Ok(load_model_with_metadata(path)?.model)
}

/// Reads any saved model and its metadata from `path` (errors name the path; files larger
/// than [`crate::model::MAX_MODEL_FILE_BYTES`] are refused unread).
pub fn load_model_with_metadata(path: impl AsRef<Path>) -> Result<SavedModel> {
    let path = path.as_ref();
    let json = read_model_file(path)?;
    model_from_json_with_metadata(&json).map_err(|e| in_file(path, e))
}
