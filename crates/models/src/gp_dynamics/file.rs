//! The GP dynamics model's fitted state in a model file ([`crate::file`]): the standardisers
//! and, per output, the hyperparameters, the (lengthscale-divided) training inputs and the
//! targets. The factorisation and `α` are recomputed on reading from exactly these numbers, so a
//! reloaded model predicts bit for bit as the fitted one.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::fit::output_gp_scaled;
use super::state::{GpFit, Standardiser};
use super::GpDynamics;
use crate::data::{check_finite, check_len};
use crate::error::{ModelError, Result};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputState {
    lengthscales: Vec<f64>,
    signal_var: f64,
    noise_var: f64,
    xl: Vec<f64>,
    y: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitState {
    x_scale: Standardiser,
    y_scale: Standardiser,
    m: usize,
    dim: usize,
    outputs: Vec<OutputState>,
}

impl GpDynamics {
    /// The fitted state as JSON (`null` before the first fit).
    pub fn state_json(&self) -> Result<serde_json::Value> {
        let Some(f) = self.fitted.as_ref() else {
            return Ok(serde_json::Value::Null);
        };
        let st = FitState {
            x_scale: f.x_scale.clone(),
            y_scale: f.y_scale.clone(),
            m: f.m,
            dim: f.dim,
            outputs: f
                .outputs
                .iter()
                .map(|o| OutputState {
                    lengthscales: o.lengthscales.clone(),
                    signal_var: o.signal_var,
                    noise_var: o.noise_var,
                    xl: o.xl.clone(),
                    y: o.y.clone(),
                })
                .collect(),
        };
        Ok(serde_json::to_value(st)?)
    }

    /// Restore [`GpDynamics::state_json`]'s output (sizes checked against the configuration's
    /// encoding; a kernel matrix that is no longer positive definite is an error).
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        if state.is_null() {
            self.fitted = None;
            return Ok(());
        }
        let st: FitState = serde_json::from_value(state.clone())?;
        let enc = self.config.encoding.clone();
        let (d, ds) = (enc.input_dim(), enc.state_dim);
        check_len("model file input width", d, st.dim)?;
        check_len("model file outputs", ds, st.outputs.len())?;
        st.x_scale.check_file("model file x_scale", d)?;
        st.y_scale.check_file("model file y_scale", ds)?;
        if st.m == 0 {
            return Err(ModelError::InvalidConfig {
                field: "model file m",
                value: "0".into(),
                reason: "a fitted GP holds at least one point",
            });
        }
        let mut outputs = Vec::with_capacity(ds);
        for o in st.outputs {
            check_len("model file lengthscales", d, o.lengthscales.len())?;
            check_len("model file xl [M, D]", st.m * d, o.xl.len())?;
            check_len("model file y [M]", st.m, o.y.len())?;
            check_finite("model file xl", &o.xl)?;
            check_finite("model file y", &o.y)?;
            let hyp = [o.signal_var, o.noise_var];
            if o.lengthscales
                .iter()
                .chain(&hyp)
                .any(|v| !(v.is_finite() && *v > 0.0))
            {
                return Err(ModelError::InvalidConfig {
                    field: "model file hyperparameters",
                    value: format!("{:?} {hyp:?}", o.lengthscales),
                    reason: "lengthscales and variances must be positive and finite",
                });
            }
            outputs.push(output_gp_scaled(
                o.xl,
                st.m,
                d,
                o.y,
                o.lengthscales,
                o.signal_var,
                o.noise_var,
            )?);
        }
        self.fitted = Some(Arc::new(GpFit {
            x_scale: st.x_scale,
            y_scale: st.y_scale,
            m: st.m,
            dim: d,
            outputs,
            encoding: enc,
        }));
        Ok(())
    }
}
