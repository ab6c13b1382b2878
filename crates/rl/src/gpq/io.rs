//! Saving and loading a GP-Q / GP-SARSA agent: the config, every model's state (`QModel::save`),
//! the step and refit counters, the decayed learning rate and the early-stop flag. The dataset and
//! the pending transitions are not saved: a loaded agent acts and evaluates, and a further refit
//! starts from an empty dataset.

use super::agent::GpqAgent;
use super::config::GpqConfig;
use super::models::build::from_config;
use crate::error::{Result, RlError};

/// What [`GpqAgent`] writes to a checkpoint.
#[derive(serde::Serialize, serde::Deserialize)]
struct GpqState {
    agent: String,
    config: GpqConfig,
    models: Vec<serde_json::Value>,
    steps: u64,
    refits: u64,
    lr: f64,
    frozen: bool,
}

impl GpqAgent {
    /// [`crate::agent::Agent::save`].
    pub(super) fn save_state(&self) -> Result<serde_json::Value> {
        let models = self
            .models
            .iter()
            .map(|m| m.save())
            .collect::<Result<Vec<_>>>()?;
        Ok(serde_json::to_value(GpqState {
            agent: "gpq".into(),
            config: self.cfg.clone(),
            models,
            steps: self.steps,
            refits: self.refits,
            lr: self.lr,
            frozen: self.frozen,
        })?)
    }

    /// [`crate::agent::Agent::load`]: the checkpoint must come from an agent with the same action
    /// encoding and model kind; its models are rebuilt empty from this agent's config and loaded.
    pub(super) fn load_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: GpqState = serde_json::from_value(state.clone())?;
        if s.agent != "gpq"
            || s.config.action_encoding != self.cfg.action_encoding
            || s.config.model.kind() != self.cfg.model.kind()
        {
            return Err(RlError::Checkpoint(
                "GP-Q checkpoint does not match this config".into(),
            ));
        }
        let dim = self.input_dim();
        self.models.clear();
        for (mi, v) in s.models.iter().enumerate() {
            let mut m = from_config(&self.cfg, dim, &[], &[], self.model_seed(mi))?;
            m.load(v)?;
            self.models.push(m);
        }
        self.steps = s.steps;
        self.refits = s.refits;
        self.lr = s.lr;
        self.frozen = s.frozen;
        Ok(())
    }
}
