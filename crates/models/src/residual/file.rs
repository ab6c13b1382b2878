//! The residual model's fitted state in a model file ([`crate::file`]): the SIM2GP part (its own
//! model-file content, simulator checks included), the NLM part, and whether the last fit kept
//! the NLM.

use serde::{Deserialize, Serialize};

use super::Residual;
use crate::error::Result;
use crate::sim2gp::Sim2Gp;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResidualState {
    sim2gp: serde_json::Value,
    nlm: serde_json::Value,
    fitted: bool,
    active: bool,
}

impl Residual {
    /// The fitted state as JSON.
    pub fn state_json(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(ResidualState {
            sim2gp: self.base.state_json()?,
            nlm: self.nlm.state_json()?,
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
        self.base = base;
        self.nlm = nlm;
        self.fitted = st.fitted;
        self.active = st.active;
        Ok(())
    }
}
