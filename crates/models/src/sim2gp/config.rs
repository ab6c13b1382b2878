//! The configuration of a SIM2GP model: the prior over the physical parameters, their
//! parameterisation, the observation noise, the Gauss-Newton / Levenberg-Marquardt fit and the
//! kind of posterior function sample.

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// How the fitted coordinates `φ` map to the physical parameters `θ`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameterisation {
    /// `θ = φ` for every parameter.
    Linear,
    /// `θ = exp(φ)` for every parameter (every prior mean must be positive): the prior is a
    /// log-normal on `θ`, the fit cannot leave the positive orthant, and `∂f/∂φ = ∂f/∂θ ·
    /// diag(θ)`.
    Log,
    /// `θ = exp(φ)` for the parameters whose prior mean is positive, `θ = φ` for the others
    /// (the default: physical constants such as lengths, masses and frictions are positive).
    #[default]
    Auto,
}

/// The prior standard deviation of `φ`, per parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorScale {
    /// Relative: std `c · |θ₀_i|` for a linear parameter, `c` for a log parameter (the std of
    /// `log θ_i`, i.e. `c · θ₀_i` to first order) — the same spread in both
    /// parameterisations. A linear parameter with `θ₀_i = 0` gets std `c`.
    Relative(f64),
    /// Absolute standard deviations in the fitted coordinates `φ` (`d_θ` positive entries).
    Std(Vec<f64>),
    /// Prior precisions `P₀ = diag(p)` in the fitted coordinates (`d_θ` entries `≥ 0`; `0` is a
    /// flat prior on that coordinate, so the data alone must identify it).
    Precision(Vec<f64>),
}

impl Default for PriorScale {
    fn default() -> Self {
        PriorScale::Relative(0.5)
    }
}

/// The observation noise `σ²` per output (state entry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseModel {
    /// Known noise variances (`d_s` positive entries, or one entry for every output).
    Fixed(Vec<f64>),
    /// Estimated as the residual variance at the MAP: start from `init` (every output), fit,
    /// set `σ²_d = max(floor, mean_n r_{n,d}²)`, refit; `rounds` fits in all (an alternating,
    /// EM-style maximisation of the joint density in `(θ, σ²)` without a degrees-of-freedom
    /// correction).
    Residual {
        /// The variance of the first fit.
        init: f64,
        /// Number of fits (`≥ 1`).
        rounds: usize,
    },
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel::Residual {
            init: 1e-4,
            rounds: 3,
        }
    }
}

/// What [`crate::sim2gp::Sim2Gp::sample`](crate::model::DynamicsModel::sample) returns: one
/// draw `φ ~ N(φ_MAP, Σ_φ)` plugged into either model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleKind {
    /// The nonlinear simulator at the sampled `θ` (physically consistent; the default).
    #[default]
    Nonlinear,
    /// The linearised GP sample `f_MAP(x) + J(x) (φ − φ_MAP)`: a sample of the Laplace GP.
    Linearised,
}

/// Configuration of [`crate::sim2gp::Sim2Gp`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sim2GpConfig {
    /// Prior mean `θ₀` in physical units (`d_θ` entries); `None`: the simulator's nominal
    /// parameters [`crate::sim::Simulator::params`].
    pub prior_mean: Option<Vec<f64>>,
    /// Prior spread (default: relative 0.5).
    pub prior_scale: PriorScale,
    /// Parameterisation of `θ` (default [`Parameterisation::Auto`]).
    pub parameterisation: Parameterisation,
    /// Observation noise (default: residual variance at the MAP, 3 rounds from `1e-4`).
    pub noise: NoiseModel,
    /// Smallest noise variance (default `1e-8`).
    pub noise_floor: f64,
    /// Levenberg-Marquardt iterations per fit (default 100).
    pub max_iters: usize,
    /// Stop when an accepted step moves `φ` by at most `tol (‖φ‖∞ + tol)` in the max-norm
    /// (default `1e-12`), or decreases the objective by at most `1e-15` relatively (no
    /// measurable progress left).
    pub tol: f64,
    /// Sample kind (default [`SampleKind::Nonlinear`]).
    pub sample_kind: SampleKind,
}

impl Default for Sim2GpConfig {
    fn default() -> Self {
        Self {
            prior_mean: None,
            prior_scale: PriorScale::default(),
            parameterisation: Parameterisation::default(),
            noise: NoiseModel::default(),
            noise_floor: 1e-8,
            max_iters: 100,
            tol: 1e-12,
            sample_kind: SampleKind::default(),
        }
    }
}

fn invalid(field: &'static str, value: impl std::fmt::Debug, reason: &'static str) -> ModelError {
    ModelError::InvalidConfig {
        field,
        value: format!("{value:?}"),
        reason,
    }
}

impl Sim2GpConfig {
    /// Check every field that does not depend on the simulator (lengths are checked against the
    /// simulator by [`crate::sim2gp::Sim2Gp::new`]).
    pub fn validate(&self) -> Result<()> {
        if let Some(m) = &self.prior_mean {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(invalid("prior_mean", m, "entries must be finite"));
            }
        }
        match &self.prior_scale {
            PriorScale::Relative(c) => {
                if !(c.is_finite() && *c > 0.0) {
                    return Err(invalid("prior_scale.relative", c, "must be positive"));
                }
            }
            PriorScale::Std(s) => {
                if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(invalid("prior_scale.std", s, "entries must be positive"));
                }
            }
            PriorScale::Precision(p) => {
                if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                    return Err(invalid(
                        "prior_scale.precision",
                        p,
                        "entries must be finite and >= 0",
                    ));
                }
            }
        }
        if !(self.noise_floor.is_finite() && self.noise_floor > 0.0) {
            return Err(invalid("noise_floor", self.noise_floor, "must be positive"));
        }
        match &self.noise {
            NoiseModel::Fixed(v) => {
                if v.is_empty() || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(invalid("noise.fixed", v, "one or d_s positive variances"));
                }
            }
            NoiseModel::Residual { init, rounds } => {
                if !(init.is_finite() && *init > 0.0) {
                    return Err(invalid("noise.residual.init", init, "must be positive"));
                }
                if *rounds == 0 {
                    return Err(invalid("noise.residual.rounds", rounds, "must be >= 1"));
                }
            }
        }
        if self.max_iters == 0 {
            return Err(invalid("max_iters", self.max_iters, "must be >= 1"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and >= 0"));
        }
        Ok(())
    }
}
