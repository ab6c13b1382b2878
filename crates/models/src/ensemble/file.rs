//! The ensemble's fitted state in a model file ([`crate::file`]): the standardisers, every
//! member's network and log-variance bounds, and the mean aleatoric variance.

use std::sync::Arc;

use gprl_nn::Mlp;
use serde::{Deserialize, Serialize};

use super::state::{EnsembleFit, Member};
use super::Ensemble;
use crate::data::{check_finite, check_len};
use crate::error::{ModelError, Result};
use crate::gp_dynamics::Standardiser;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MemberState {
    net: Mlp<f64>,
    max_lv: Vec<f64>,
    min_lv: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitState {
    x_scale: Standardiser,
    y_scale: Standardiser,
    members: Vec<MemberState>,
    noise_var: Vec<f64>,
}

impl Ensemble {
    /// The fitted state as JSON (`null` before the first fit).
    pub fn state_json(&self) -> Result<serde_json::Value> {
        let Some(f) = self.fitted.as_ref() else {
            return Ok(serde_json::Value::Null);
        };
        let st = FitState {
            x_scale: f.x_scale.clone(),
            y_scale: f.y_scale.clone(),
            members: f
                .members
                .iter()
                .map(|m| MemberState {
                    net: m.net.clone(),
                    max_lv: m.max_lv.clone(),
                    min_lv: m.min_lv.clone(),
                })
                .collect(),
            noise_var: f.noise_var.clone(),
        };
        Ok(serde_json::to_value(st)?)
    }

    /// Restore [`Ensemble::state_json`]'s output (sizes checked against the configuration).
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        if state.is_null() {
            self.fitted = None;
            return Ok(());
        }
        let st: FitState = serde_json::from_value(state.clone())?;
        let enc = self.config.encoding.clone();
        let (d, ds) = (enc.input_dim(), enc.state_dim);
        st.x_scale.check_file("model file x_scale", d)?;
        st.y_scale.check_file("model file y_scale", ds)?;
        check_len("model file noise_var", ds, st.noise_var.len())?;
        check_finite("model file noise_var", &st.noise_var)?;
        if st.members.len() != self.config.members {
            return Err(ModelError::InvalidConfig {
                field: "model file members",
                value: st.members.len().to_string(),
                reason: "not the configuration's number of members",
            });
        }
        let mut members = Vec::with_capacity(st.members.len());
        for m in st.members {
            check_len("model file member input", d, m.net.input_dim())?;
            check_len("model file member output", 2 * ds, m.net.output_dim())?;
            check_len("model file max_lv", ds, m.max_lv.len())?;
            check_len("model file min_lv", ds, m.min_lv.len())?;
            check_finite("model file member parameters", &m.net.params)?;
            members.push(Member {
                net: m.net,
                max_lv: m.max_lv,
                min_lv: m.min_lv,
            });
        }
        self.fitted = Some(Arc::new(EnsembleFit {
            encoding: enc,
            x_scale: st.x_scale,
            y_scale: st.y_scale,
            members,
            noise_var: st.noise_var,
        }));
        Ok(())
    }
}
