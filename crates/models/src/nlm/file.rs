//! The NLM's fitted state in a model file ([`crate::file`]): the scalers, the feature network,
//! the weight posterior, `log β` and the effective dimension's covariance choice. Reading checks
//! every size against the model's encoding before anything is built.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::features::{FeatureNet, Scaler};
use super::fit::{DimCov, Fitted, NeuralLinear};
use super::fsvi::FsviNeuralLinear;
use super::objective::Posterior;
use super::predict::Predictor;
use crate::data::{check_finite, check_len, Encoding};
use crate::error::Result;

/// A fitted last layer as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FittedState {
    x_scaler: Scaler,
    y_scaler: Scaler,
    net: FeatureNet,
    post: Posterior,
    log_beta: Vec<f64>,
    /// `Some(log α)` for the prior covariance, `None` for the posterior one (FSVI).
    dim_cov_log_alpha: Option<Vec<f64>>,
}

impl FittedState {
    pub(crate) fn of(f: &Fitted) -> Self {
        Self {
            x_scaler: f.pred.x_scaler.clone(),
            y_scaler: f.pred.y_scaler.clone(),
            net: f.pred.net.clone(),
            post: f.post.clone(),
            log_beta: f.log_beta.clone(),
            dim_cov_log_alpha: match &f.dim_cov {
                DimCov::Prior(a) => Some(a.clone()),
                DimCov::Posterior => None,
            },
        }
    }

    /// The fitted state for `encoding`; every size checked.
    pub(crate) fn into_fitted(self, encoding: &Encoding) -> Result<Fitted> {
        let (din, ds) = (encoding.input_dim(), encoding.state_dim);
        check_len("model file x_scaler", din, self.x_scaler.dim())?;
        check_len("model file x_scaler std", din, self.x_scaler.std.len())?;
        check_len("model file y_scaler", ds, self.y_scaler.dim())?;
        check_len("model file y_scaler std", ds, self.y_scaler.std.len())?;
        check_len("model file network input", din, self.net.mlp.input_dim())?;
        let p = self.net.num_features();
        check_len("model file posterior features", p, self.post.p)?;
        check_len("model file posterior outputs", ds, self.post.d)?;
        check_len("model file posterior mean", ds * p, self.post.mean.len())?;
        check_len(
            "model file posterior factor",
            ds * p * p,
            self.post.factor.len(),
        )?;
        check_len("model file log_beta", ds, self.log_beta.len())?;
        check_finite("model file posterior mean", &self.post.mean)?;
        check_finite("model file posterior factor", &self.post.factor)?;
        check_finite("model file log_beta", &self.log_beta)?;
        check_finite("model file x_scaler", &self.x_scaler.mean)?;
        check_finite("model file y_scaler", &self.y_scaler.mean)?;
        let dim_cov = match self.dim_cov_log_alpha {
            Some(a) => {
                if a.len() != 1 {
                    check_len("model file log_alpha", ds, a.len())?;
                }
                check_finite("model file log_alpha", &a)?;
                DimCov::Prior(a)
            }
            None => DimCov::Posterior,
        };
        Ok(Fitted {
            pred: Arc::new(Predictor::new(
                encoding.clone(),
                self.x_scaler,
                self.y_scaler,
                self.net,
            )),
            post: self.post,
            log_beta: self.log_beta,
            dim_cov,
        })
    }
}

/// A fitted state (or none) as JSON.
fn state_value(f: Option<&Fitted>) -> Result<serde_json::Value> {
    Ok(match f {
        Some(f) => serde_json::to_value(FittedState::of(f))?,
        None => serde_json::Value::Null,
    })
}

/// The fitted state of a JSON value (`null`: none) for `encoding`.
fn fitted_of(state: &serde_json::Value, encoding: &Encoding) -> Result<Option<Fitted>> {
    match state {
        serde_json::Value::Null => Ok(None),
        v => {
            let s: FittedState = serde_json::from_value(v.clone())?;
            Ok(Some(s.into_fitted(encoding)?))
        }
    }
}

impl NeuralLinear {
    /// The fitted state as JSON (`null` before the first fit).
    pub fn state_json(&self) -> Result<serde_json::Value> {
        state_value(self.fitted_state())
    }

    /// Restore [`NeuralLinear::state_json`]'s output into this (unfitted or fitted) model.
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let fitted = fitted_of(state, self.encoding())?;
        self.set_fitted(fitted);
        Ok(())
    }
}

impl FsviNeuralLinear {
    /// The fitted state as JSON (`null` before the first fit; the prior is not part of it).
    pub fn state_json(&self) -> Result<serde_json::Value> {
        state_value(self.fitted_state())
    }

    /// Restore [`FsviNeuralLinear::state_json`]'s output into this model.
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let fitted = fitted_of(state, self.encoding())?;
        self.set_fitted(fitted);
        Ok(())
    }
}
