//! The resolved prior `φ ~ N(φ₀, P₀⁻¹)` (`P₀ = diag(p)`, entries may be 0 for a flat prior)
//! and the map `θ(φ)` between fitted coordinates and physical parameters.

use serde::{Deserialize, Serialize};

use crate::data::check_len;
use crate::error::{ModelError, Result};
use crate::sim::Simulator;

use super::config::{Parameterisation, PriorScale, Sim2GpConfig};

/// The prior and parameterisation of a SIM2GP model, resolved against a simulator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamPrior {
    /// Per parameter: `θ_i = exp(φ_i)` (`true`) or `θ_i = φ_i` (`false`).
    pub log: Vec<bool>,
    /// Prior mean `φ₀`.
    pub mean: Vec<f64>,
    /// Diagonal prior precision `P₀` (entries `≥ 0`).
    pub precision: Vec<f64>,
}

impl ParamPrior {
    /// Resolve `cfg` (validated here) for `sim`.
    pub fn new(sim: &dyn Simulator, cfg: &Sim2GpConfig) -> Result<Self> {
        cfg.validate()?;
        let p = sim.params().len();
        check_len("simulator param_names", p, sim.param_names().len())?;
        let theta0: Vec<f64> = match &cfg.prior_mean {
            Some(m) => {
                check_len("prior_mean [d_θ]", p, m.len())?;
                m.clone()
            }
            None => sim.params().to_vec(),
        };
        crate::data::check_finite("prior mean θ₀", &theta0)?;
        let log: Vec<bool> = match cfg.parameterisation {
            Parameterisation::Linear => vec![false; p],
            Parameterisation::Auto => theta0.iter().map(|&t| t > 0.0).collect(),
            Parameterisation::Log => {
                if let Some(&bad) = theta0.iter().find(|&&t| t <= 0.0) {
                    return Err(ModelError::InvalidConfig {
                        field: "parameterisation",
                        value: format!("log with θ₀ entry {bad}"),
                        reason: "a log parameterisation needs every prior mean > 0",
                    });
                }
                vec![true; p]
            }
        };
        let mean: Vec<f64> = theta0
            .iter()
            .zip(&log)
            .map(|(&t, &l)| if l { t.ln() } else { t })
            .collect();
        let precision: Vec<f64> = match &cfg.prior_scale {
            PriorScale::Relative(c) => theta0
                .iter()
                .zip(&log)
                .map(|(&t, &l)| {
                    let s = if l || t == 0.0 { *c } else { c * t.abs() };
                    1.0 / (s * s)
                })
                .collect(),
            PriorScale::Std(s) => {
                check_len("prior_scale.std [d_θ]", p, s.len())?;
                s.iter().map(|v| 1.0 / (v * v)).collect()
            }
            PriorScale::Precision(q) => {
                check_len("prior_scale.precision [d_θ]", p, q.len())?;
                q.clone()
            }
        };
        if let Some(&bad) = precision.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::InvalidConfig {
                field: "prior_scale",
                value: bad.to_string(),
                reason: "the prior precision must be finite",
            });
        }
        Ok(Self {
            log,
            mean,
            precision,
        })
    }

    /// `d_θ`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Physical parameters `θ(φ)`.
    pub fn theta(&self, phi: &[f64]) -> Vec<f64> {
        phi.iter()
            .zip(&self.log)
            .map(|(&f, &l)| if l { f.exp() } else { f })
            .collect()
    }

    /// Fitted coordinates `φ(θ)` (`ln θ_i` for a log parameter; `θ_i ≤ 0` there is an error).
    pub fn phi(&self, theta: &[f64]) -> Result<Vec<f64>> {
        check_len("θ [d_θ]", self.dim(), theta.len())?;
        theta
            .iter()
            .zip(&self.log)
            .map(|(&t, &l)| {
                if !l {
                    Ok(t)
                } else if t > 0.0 {
                    Ok(t.ln())
                } else {
                    Err(ModelError::InvalidConfig {
                        field: "θ",
                        value: t.to_string(),
                        reason: "a log-parameterised entry must be > 0",
                    })
                }
            })
            .collect()
    }

    /// `∂θ_i/∂φ_i` at `θ` (`θ_i` for a log parameter, 1 otherwise): `∂f/∂φ = ∂f/∂θ · diag`.
    pub fn chain(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .zip(&self.log)
            .map(|(&t, &l)| if l { t } else { 1.0 })
            .collect()
    }

    /// The prior term `½ (φ − φ₀)ᵀ P₀ (φ − φ₀)`.
    pub fn energy(&self, phi: &[f64]) -> f64 {
        0.5 * phi
            .iter()
            .zip(&self.mean)
            .zip(&self.precision)
            .map(|((f, m), p)| p * (f - m) * (f - m))
            .sum::<f64>()
    }
}
