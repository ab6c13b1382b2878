//! Action priors / search distributions and their weighted M-steps.
//!
//! * [`Gaussian`]: `N(μ, Σ)` over a flat vector, full or diagonal covariance (black-box search,
//!   episodic policy search over feature weights).
//! * [`Coloured`]: iCEM's power-law (1/f^β) noise per action dimension.
//! * [`MatrixNormal`]: the Gaussian-process prior over continuous time with covariance
//!   `C(h) ⊗ Σ_out`, kernels SE, Matérn 1/2, 3/2, 5/2, periodic, or white noise (independent).
//!
//! [`PriorConfig`] builds the MPC prior from the action bounds as the CoRL 2022 code's
//! `design_moments` does: `mean_fn = (hi + lo)/2`, kernel variance (scale) 1000 and
//! `Σ_out = diag((hi − lo)² / 4 / 1000)`, so the prior marginal standard deviation is `(hi − lo)/2`.

pub mod coloured;
pub mod gaussian;
pub mod kernel;
pub mod matrix_normal;

use std::str::FromStr;

use rand::Rng;
use serde::{Deserialize, Serialize};

pub use coloured::Coloured;
pub use gaussian::{weighted_moments, Gaussian, MSTEP_JITTER};
pub use kernel::{TimeKernel, TimeKernelKind};
pub use matrix_normal::MatrixNormal;

use crate::error::{ControlError, Result};

/// Which action prior an MPC planner samples from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PriorKind {
    /// Independent Gaussian noise per time step (white-noise kernel).
    Independent,
    /// Power-law coloured noise (iCEM), exponent `beta`.
    Coloured,
    /// GP prior, squared-exponential kernel.
    GpSe,
    /// GP prior, Matérn 1/2.
    GpMatern12,
    /// GP prior, Matérn 3/2.
    GpMatern32,
    /// GP prior, Matérn 5/2.
    GpMatern52,
    /// GP prior, periodic kernel.
    GpPeriodic,
}

/// Accepted prior names (for error messages and CLI help).
pub const PRIOR_NAMES: &str =
    "independent, coloured, gp-se, gp-matern12, gp-matern32, gp-matern52, gp-periodic";

impl PriorKind {
    /// All kinds, in table order.
    pub const ALL: [PriorKind; 7] = [
        PriorKind::Independent,
        PriorKind::Coloured,
        PriorKind::GpSe,
        PriorKind::GpMatern12,
        PriorKind::GpMatern32,
        PriorKind::GpMatern52,
        PriorKind::GpPeriodic,
    ];

    /// Canonical name, e.g. `"gp-se"`.
    pub fn name(&self) -> &'static str {
        match self {
            PriorKind::Independent => "independent",
            PriorKind::Coloured => "coloured",
            PriorKind::GpSe => "gp-se",
            PriorKind::GpMatern12 => "gp-matern12",
            PriorKind::GpMatern32 => "gp-matern32",
            PriorKind::GpMatern52 => "gp-matern52",
            PriorKind::GpPeriodic => "gp-periodic",
        }
    }

    /// The time kernel family of a GP (or independent) prior; `None` for coloured noise.
    pub fn kernel_kind(&self) -> Option<TimeKernelKind> {
        match self {
            PriorKind::Independent => Some(TimeKernelKind::White),
            PriorKind::Coloured => None,
            PriorKind::GpSe => Some(TimeKernelKind::Se),
            PriorKind::GpMatern12 => Some(TimeKernelKind::Matern12),
            PriorKind::GpMatern32 => Some(TimeKernelKind::Matern32),
            PriorKind::GpMatern52 => Some(TimeKernelKind::Matern52),
            PriorKind::GpPeriodic => Some(TimeKernelKind::Periodic),
        }
    }
}

impl FromStr for PriorKind {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self> {
        let k = match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "independent" | "white" | "iid" => PriorKind::Independent,
            "coloured" | "colored" | "coloured-noise" => PriorKind::Coloured,
            "gp-se" | "se" | "gp-rbf" => PriorKind::GpSe,
            "gp-matern12" | "matern12" | "gp-m12" => PriorKind::GpMatern12,
            "gp-matern32" | "matern32" | "gp-m32" => PriorKind::GpMatern32,
            "gp-matern52" | "matern52" | "gp-m52" => PriorKind::GpMatern52,
            "gp-periodic" | "periodic" => PriorKind::GpPeriodic,
            _ => {
                return Err(ControlError::UnknownPrior {
                    name: s.to_string(),
                    expected: PRIOR_NAMES,
                })
            }
        };
        Ok(k)
    }
}

fn default_lengthscale() -> f64 {
    1.0
}
fn default_beta() -> f64 {
    2.5
}
fn default_period() -> f64 {
    1.5
}
fn default_scale() -> f64 {
    1000.0
}

/// Configuration of an MPC action prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorConfig {
    /// Prior family (default `gp-se`).
    #[serde(default = "PriorConfig::default_kind")]
    pub kind: PriorKind,
    /// GP kernel lengthscale in seconds (default 1 s, as in the reference MPC runs); > 0.
    #[serde(default = "default_lengthscale")]
    pub lengthscale: f64,
    /// Coloured-noise exponent β (default 2.5, iCEM); ≥ 0.
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Period of the periodic kernel in seconds (default 1.5); > 0.
    #[serde(default = "default_period")]
    pub period: f64,
    /// Kernel scale σ (default 1000; `Σ_out` is divided by it so the marginal is unchanged).
    #[serde(default = "default_scale")]
    pub kernel_scale: f64,
    /// Prior marginal standard deviation of each action; default `(hi − lo)/2`.
    #[serde(default)]
    pub noise_std: Option<f64>,
    /// Fit only the diagonal of the row covariance (independent posterior in time).
    #[serde(default)]
    pub diagonal: bool,
}

impl Default for PriorConfig {
    fn default() -> Self {
        Self {
            kind: PriorKind::GpSe,
            lengthscale: default_lengthscale(),
            beta: default_beta(),
            period: default_period(),
            kernel_scale: default_scale(),
            noise_std: None,
            diagonal: false,
        }
    }
}

impl PriorConfig {
    fn default_kind() -> PriorKind {
        PriorKind::GpSe
    }

    /// A default config of the given kind.
    pub fn of(kind: PriorKind) -> Self {
        Self {
            kind,
            ..Self::default()
        }
    }

    /// Check ranges: lengthscale, period, scale > 0 and finite, β ≥ 0, noise_std > 0.
    pub fn validate(&self) -> Result<()> {
        let pos = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ControlError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be positive and finite",
                })
            }
        };
        pos("prior.lengthscale", self.lengthscale)?;
        pos("prior.period", self.period)?;
        pos("prior.kernel_scale", self.kernel_scale)?;
        if let Some(s) = self.noise_std {
            pos("prior.noise_std", s)?;
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(ControlError::InvalidConfig {
                field: "prior.beta",
                value: self.beta.to_string(),
                reason: "must be non-negative",
            });
        }
        Ok(())
    }

    /// The MPC prior over `horizon` steps of length `dt` starting at time index `start`, for an
    /// action box `[lo, hi]`.
    pub fn build(
        &self,
        horizon: usize,
        dt: f64,
        start: usize,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<Policy> {
        self.validate()?;
        let d = lo.len();
        let mean_fn: Vec<f64> = (0..d).map(|j| 0.5 * (lo[j] + hi[j])).collect();
        let std0: Vec<f64> = (0..d)
            .map(|j| self.noise_std.unwrap_or(0.5 * (hi[j] - lo[j])))
            .collect();
        match self.kind.kernel_kind() {
            None => Ok(Policy::Coloured(Coloured::new(
                horizon, mean_fn, std0, self.beta,
            ))),
            Some(kk) => {
                let kernel = TimeKernel::new(kk, self.lengthscale, self.kernel_scale, self.period);
                let t: Vec<f64> = (0..horizon).map(|i| dt * (start + i) as f64).collect();
                let cov_out: Vec<f64> = std0.iter().map(|s| s * s / self.kernel_scale).collect();
                Ok(Policy::MatrixNormal(MatrixNormal::new(
                    kernel,
                    t,
                    mean_fn,
                    cov_out,
                    self.diagonal,
                )?))
            }
        }
    }
}

/// A search distribution: one of the priors above, with a common interface for the planners.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per planner, never in bulk
pub enum Policy {
    /// Vector Gaussian.
    Gaussian(Gaussian),
    /// Matrix-normal (GP / independent) over `[T, d]`.
    MatrixNormal(MatrixNormal),
    /// iCEM coloured noise over `[T, d]`.
    Coloured(Coloured),
}

impl Policy {
    /// Flat dimension of one sample.
    pub fn dim(&self) -> usize {
        match self {
            Policy::Gaussian(g) => g.dim(),
            Policy::MatrixNormal(m) => m.dim(),
            Policy::Coloured(c) => c.dim(),
        }
    }

    /// Scratch length `sample_into` needs.
    pub fn scratch_len(&self) -> usize {
        match self {
            Policy::Coloured(c) => c.horizon + 2 * (c.horizon / 2 + 1),
            _ => self.dim(),
        }
    }

    /// One draw into `out` (length `dim`), `scratch` of length `scratch_len`.
    pub fn sample_into<R: Rng>(&self, rng: &mut R, out: &mut [f64], scratch: &mut [f64]) {
        match self {
            Policy::Gaussian(g) => g.sample_into(rng, out, scratch),
            Policy::MatrixNormal(m) => m.sample_into(rng, out, scratch),
            Policy::Coloured(c) => c.sample_into(rng, out, scratch),
        }
    }

    /// Weighted M-step; returns `true` when the covariance fallback (jitter) was used.
    pub fn m_step(&mut self, samples: &[f64], w: &[f64], update_cov: bool) -> bool {
        match self {
            Policy::Gaussian(g) => g.m_step(samples, w, update_cov),
            Policy::MatrixNormal(m) => m.m_step(samples, w, update_cov),
            Policy::Coloured(c) => c.m_step(samples, w, update_cov),
        }
    }

    /// The mean (actions, flat).
    pub fn mean(&self) -> Vec<f64> {
        match self {
            Policy::Gaussian(g) => g.mean.clone(),
            Policy::MatrixNormal(m) => m.full_mean(),
            Policy::Coloured(c) => c.mean.clone(),
        }
    }

    /// Marginal standard deviations (flat).
    pub fn std(&self) -> Vec<f64> {
        match self {
            Policy::Gaussian(g) => (0..g.dim()).map(|i| g.cov[(i, i)].sqrt()).collect(),
            Policy::MatrixNormal(m) => m.std(),
            Policy::Coloured(c) => c.std.clone(),
        }
    }

    /// Restore the prior covariance (keeping the mean).
    pub fn reset_covariance(&mut self) {
        match self {
            Policy::Gaussian(g) => g.reset_covariance(),
            Policy::MatrixNormal(m) => m.reset_covariance(),
            Policy::Coloured(c) => c.std = c.std_init.clone(),
        }
    }

    /// Receding-horizon shift by `steps` control steps of length `dt`: the GP time shift for
    /// matrix-normal priors (with `anneal`), a plain shift for the others. `bounds` clips means.
    pub fn shift(
        &mut self,
        steps: usize,
        dt: f64,
        anneal: f64,
        bounds: Option<(&[f64], &[f64])>,
    ) -> Result<()> {
        match self {
            Policy::MatrixNormal(m) => {
                let t_new: Vec<f64> = m.t.iter().map(|t| t + dt * steps as f64).collect();
                m.shift_to(&t_new, anneal, bounds)
            }
            Policy::Coloured(c) => {
                c.shift(steps);
                Ok(())
            }
            Policy::Gaussian(g) => {
                let n = g.dim();
                let s = steps.min(n);
                let last = g.mean[n - 1];
                g.mean.copy_within(s.., 0);
                for v in g.mean[n - s..].iter_mut() {
                    *v = last;
                }
                g.reset_covariance();
                Ok(())
            }
        }
    }
}
