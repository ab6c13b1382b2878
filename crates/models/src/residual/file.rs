//! The residual model's fitted state in a model file ([`crate::file`]): the SIM2GP part (its own
//! model-file content, simulator checks included), the NLM part, and whether the last fit kept
//! the NLM.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use super::Residual;
use crate::data::check_len;
use crate::error::{ModelError, Result};
use crate::nlm::{FsviNeuralLinear, SeArdPrior};
use crate::sim2gp::Sim2Gp;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResidualState {
    sim2gp: serde_json::Value,
    nlm: serde_json::Value,
    /// The FSVI part's fitted state and its prior (`sim2gp-fsvi`, after a fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fsvi: Option<(serde_json::Value, SeArdPrior)>,
    fitted: bool,
    active: bool,
}

impl Residual {
    /// The fitted state as JSON.
    pub fn state_json(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(ResidualState {
            sim2gp: self.base.state_json()?,
            nlm: self.nlm.state_json()?,
            fsvi: match &self.fsvi {
                Some((m, prior)) => Some((m.state_json()?, prior.clone())),
                None => None,
            },
            fitted: self.fitted,
            active: self.active,
        })?)
    }

    /// Restore [`Residual::state_json`]'s output (the SIM2GP part must be for this model's
    /// simulator: [`crate::ModelError::WrongEnvironment`] otherwise).
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let st: ResidualState = serde_json::from_value(state.clone())?;
        let base = Sim2Gp::from_state_json(self.sim.clone(), &st.sim2gp)?;
        let mut nlm = self.nlm.clone();
        nlm.restore_state(&st.nlm)?;
        let fsvi = match (&self.cfg.fsvi, st.fsvi) {
            (Some(f), Some((state, prior))) => {
                check_len(
                    "model file fsvi prior variances",
                    self.sim.state_dim(),
                    prior.variances.len(),
                )?;
                check_len(
                    "model file fsvi prior lengthscales",
                    self.sim.state_dim() + self.sim.action_dim(),
                    prior.lengthscales.len(),
                )?;
                let mut m = FsviNeuralLinear::new(
                    self.encoding.clone(),
                    f.fsvi_config(&self.cfg.nlm),
                    Arc::new(prior.clone()),
                )?;
                m.restore_state(&state)?;
                Some((m, prior))
            }
            (_, None) => None,
            (None, Some(_)) => {
                return Err(ModelError::InvalidConfig {
                    field: "model file fsvi",
                    value: "present".into(),
                    reason: "an FSVI part in a file whose model has no [fsvi] settings",
                })
            }
        };
        self.base = base;
        self.nlm = nlm;
        self.fsvi = fsvi;
        self.fitted = st.fitted;
        self.active = st.active;
        Ok(())
    }
}
