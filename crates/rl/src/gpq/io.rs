//! Saving and loading a GP-Q / GP-SARSA agent: the config, every model's state (`QModel::save`),
//! the step and refit counters, the decayed learning rate and the early-stop flag. The dataset and
//! the pending transitions are not saved: a loaded agent acts and evaluates, and a further refit
//! starts from an empty dataset. Models are rebuilt through the agent's model factory
//! ([`GpqAgent::with_factory`]), so a custom model survives save → load (and keep-best).

use super::agent::GpqAgent;
use super::config::GpqConfig;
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
    /// encoding and model kind, and hold one model per ring of the dataset (none before the first
    /// refit); its models are rebuilt empty through this agent's factory and loaded. Nothing
    /// changes when the checkpoint is refused.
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
        // Models exist from the first refit on: one per dataset ring.
        let expected = if s.refits == 0 {
            0
        } else {
            self.data.n_models()
        };
        if s.models.len() != expected {
            return Err(RlError::Checkpoint(format!(
                "GP-Q checkpoint after {} refits: expected {expected} models, found {}",
                s.refits,
                s.models.len()
            )));
        }
        let dim = self.input_dim();
        let models = s
            .models
            .iter()
            .enumerate()
            .map(|(mi, v)| {
                let mut m = (self.factory)(&self.cfg, dim, &[], &[], self.model_seed(mi))?;
                m.load(v)?;
                Ok(m)
            })
            .collect::<Result<Vec<_>>>()?;
        self.models = models;
        self.steps = s.steps;
        self.refits = s.refits;
        self.lr = s.lr;
        self.frozen = s.frozen;
        Ok(())
    }
}
