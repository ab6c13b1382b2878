//! Model files: any fitted dynamics model of [`ModelSpec`] as one versioned JSON document
//! (`"format": "gprl-dynamics/1"`): the simulator it was made for (name, parameter names, state
//! and action sizes), the model's specification, and its fitted state (each model's own
//! `state_json`: SIM2GP's prior and Laplace posterior, the NLM's network and weight posterior, the
//! GPs' hyperparameters and training inputs, the ensemble's networks, both parts of the residual
//! model). Reading checks the simulator first — a file made for another plant is
//! [`ModelError::WrongEnvironment`] — then every size, before a model is built; writing is atomic
//! and never replaces an existing file.
//!
//! ```
//! use std::sync::Arc;
//! use gprl_models::{file::ModelFile, sim::Plant, spec::ModelSpec, DynamicsModel};
//! let plant = Plant::pendulum_swingup();
//! let sim: Arc<dyn gprl_models::Simulator> = Arc::new(plant.nominal_simulator().clone());
//! let spec = ModelSpec::default_for("nominal")?;
//! let model = spec.build(sim.clone())?;
//! let text = ModelFile::of(&spec, model.as_ref(), sim.as_ref())?.to_json()?;
//! let back = ModelFile::from_json(&text)?.build(sim)?;
//! assert_eq!(back.name(), "nominal");
//! # Ok::<(), gprl_models::ModelError>(())
//! ```

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};
use crate::io::{read_text, write_atomic};
use crate::model::DynamicsModel;
use crate::sim::Simulator;
use crate::spec::ModelSpec;

/// The `format` tag of a model file.
pub const FORMAT: &str = "gprl-dynamics/1";

/// A model file's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The simulator's name ([`Simulator::name`]).
    pub simulator: String,
    /// The simulator's physical parameter names.
    pub param_names: Vec<String>,
    /// State dimension.
    pub state_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// The model's specification (`type` and settings).
    pub model: ModelSpec,
    /// The fitted state (the model's own layout; `null` for a model with none).
    pub state: serde_json::Value,
}

impl ModelFile {
    /// The file of `model` (built from `spec`) for the plant `sim` describes.
    pub fn of(spec: &ModelSpec, model: &dyn DynamicsModel, sim: &dyn Simulator) -> Result<Self> {
        if model.name() != spec.name() {
            return Err(ModelError::InvalidConfig {
                field: "model",
                value: model.name().to_string(),
                reason: "the model was not built from this specification",
            });
        }
        Ok(Self {
            format: FORMAT.to_string(),
            simulator: sim.name().to_string(),
            param_names: sim.param_names().iter().map(|s| s.to_string()).collect(),
            state_dim: sim.state_dim(),
            action_dim: sim.action_dim(),
            model: spec.clone(),
            state: model.state_json()?,
        })
    }

    /// As pretty-printed JSON.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Parse a model file (unknown keys and another format are errors).
    pub fn from_json(text: &str) -> Result<Self> {
        let v: serde_json::Value = serde_json::from_str(text)?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(ModelError::InvalidConfig {
                    field: "format",
                    value: format!("{other:?}"),
                    reason: "not a gprl-dynamics/1 model file",
                })
            }
        }
        let file: Self = serde_json::from_value(v)?;
        file.model.validate()?;
        Ok(file)
    }

    /// The model, for `sim`: [`ModelError::WrongEnvironment`] when the file was made for another
    /// simulator (name, parameter names or sizes).
    pub fn build(&self, sim: Arc<dyn Simulator>) -> Result<Box<dyn DynamicsModel>> {
        let names: Vec<&str> = self.param_names.iter().map(String::as_str).collect();
        if self.simulator != sim.name()
            || names != sim.param_names()
            || self.state_dim != sim.state_dim()
            || self.action_dim != sim.action_dim()
        {
            return Err(ModelError::WrongEnvironment {
                expected: format!(
                    "{} ({} states, {} actions, parameters {:?})",
                    sim.name(),
                    sim.state_dim(),
                    sim.action_dim(),
                    sim.param_names()
                ),
                found: format!(
                    "{} ({} states, {} actions, parameters {:?})",
                    self.simulator, self.state_dim, self.action_dim, self.param_names
                ),
            });
        }
        self.model.restore(sim, &self.state)
    }
}

/// Write `model`'s file to `path` (atomic; an existing file is an error).
pub fn save_model(
    path: &Path,
    spec: &ModelSpec,
    model: &dyn DynamicsModel,
    sim: &dyn Simulator,
) -> Result<()> {
    write_atomic(path, &ModelFile::of(spec, model, sim)?.to_json()?)
}

/// Read the model file `path` for `sim`: its specification and the fitted model.
pub fn load_model(
    path: &Path,
    sim: Arc<dyn Simulator>,
) -> Result<(ModelSpec, Box<dyn DynamicsModel>)> {
    let file = ModelFile::from_json(&read_text(path)?)?;
    let model = file.build(sim)?;
    Ok((file.model, model))
}
