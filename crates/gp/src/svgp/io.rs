//! Saving and loading ([`crate::GpModel::to_json`] / [`crate::GpModel::from_json`]): the
//! serialisable state of a unit (shared with the deep GP) and of the model.

use faer::Mat;
use serde::{Deserialize, Serialize};

use super::{Svgp, SvgpConfig, SvgpUnit};
use crate::error::{GpError, Result};
use crate::kernels::KernelSpec;
use crate::mean::MeanSpec;

/// The `"model"` tag of an SVGP's JSON.
pub(crate) const MODEL_TAG: &str = "svgp";

impl Svgp {
    fn to_state(&self) -> SvgpState {
        SvgpState {
            model: MODEL_TAG.into(),
            config: self.config.clone(),
            unit: UnitState::from_unit_ref(&self.unit),
            noise: self.noise(),
            noise_param: Some(self.likelihood.raw_param()),
            metadata: None,
        }
    }

    fn from_state(state: &SvgpState) -> Result<Self> {
        if state.model != MODEL_TAG {
            return Err(GpError::Serde(format!(
                "expected \"model\": {MODEL_TAG:?}, got {:?}",
                state.model
            )));
        }
        let unit = state.unit.to_unit()?;
        let mut cfg = state.config.clone();
        cfg.jitter = unit.jitter;
        let mut gp = Svgp::from_parts(
            &cfg,
            unit.kernel.clone(),
            unit.z.clone(),
            unit.mean.clone(),
            state.noise,
        )?;
        gp.unit = unit;
        if let Some(t) = state.noise_param {
            gp.likelihood.set_raw_param(t)?;
        }
        Ok(gp)
    }

    pub(super) fn to_json_impl(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_state())?)
    }

    pub(super) fn from_json_impl(s: &str) -> Result<Self> {
        let st: SvgpState = serde_json::from_str(s)?;
        Self::from_state(&st)
    }
}

/// Serialisable state of one unit (natural kernel values, `Z` and `S` row by row; `S` stores
/// only its lower triangle: row i has i + 1 entries). The kernel's unconstrained parameters are
/// saved too (`kernel_params`), so a reloaded unit is bitwise the saved one: rebuilding them from
/// the natural values (inverse softplus of a softplus) can be off in the last bits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct UnitState {
    /// Kernel with its hyperparameters.
    pub kernel: KernelSpec,
    /// The kernel's unconstrained parameters ([`crate::kernels::Kernel::params`]), which override
    /// the natural values of `kernel` when present (absent in files written before they were
    /// saved: the kernel is then rebuilt from its natural values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel_params: Option<Vec<f64>>,
    /// Inducing inputs, one row per point.
    pub inducing: Vec<Vec<f64>>,
    /// Whitened variational mean.
    pub q_mu: Vec<f64>,
    /// Lower triangle of `S`, row by row.
    pub q_sqrt: Vec<Vec<f64>>,
    /// Prior mean.
    pub mean: MeanSpec,
    /// Jitter.
    pub jitter: f64,
}

impl UnitState {
    /// State of `u`.
    pub fn from_unit_ref(u: &SvgpUnit) -> Self {
        let m = u.num_inducing();
        UnitState {
            kernel: u.kernel.spec(),
            kernel_params: Some(u.kernel.params()),
            inducing: (0..m)
                .map(|i| (0..u.input_dim()).map(|d| u.z[(i, d)]).collect())
                .collect(),
            q_mu: u.q_mu.clone(),
            q_sqrt: (0..m)
                .map(|i| (0..=i).map(|j| u.q_sqrt[(i, j)]).collect())
                .collect(),
            mean: u.mean.spec(),
            jitter: u.jitter,
        }
    }

    /// Rebuilds (and validates) the unit.
    pub fn to_unit(&self) -> Result<SvgpUnit> {
        let m = self.inducing.len();
        let d = self.inducing.first().map_or(0, |r| r.len());
        if self.inducing.iter().any(|r| r.len() != d) {
            return Err(GpError::Serde("inducing rows of unequal length".into()));
        }
        if self.q_sqrt.len() != m
            || self
                .q_sqrt
                .iter()
                .enumerate()
                .any(|(i, r)| r.len() != i + 1)
        {
            return Err(GpError::Serde(
                "q_sqrt must hold the lower triangle row by row".into(),
            ));
        }
        let mut kernel = self.kernel.build_for_dim(d)?;
        if let Some(p) = &self.kernel_params {
            if p.len() != kernel.n_params() {
                return Err(GpError::Serde(format!(
                    "kernel_params: expected {} values, found {}",
                    kernel.n_params(),
                    p.len()
                )));
            }
            kernel
                .set_params(p)
                .map_err(|e| GpError::Serde(format!("kernel_params: {e}")))?;
        }
        let unit = SvgpUnit {
            kernel,
            z: Mat::from_fn(m, d, |i, k| self.inducing[i][k]),
            q_mu: self.q_mu.clone(),
            q_sqrt: Mat::from_fn(m, m, |i, j| if i >= j { self.q_sqrt[i][j] } else { 0.0 }),
            mean: self.mean.build()?,
            jitter: self.jitter,
        };
        unit.validate()?;
        Ok(unit)
    }
}

/// Serialisable state of an [`Svgp`] (`"model": "svgp"` tags it in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SvgpState {
    /// Always `"svgp"`.
    model: String,
    /// The configuration it was built with.
    config: SvgpConfig,
    /// The variational unit.
    unit: UnitState,
    /// Likelihood noise variance σ².
    noise: f64,
    /// The noise's unconstrained parameter, which overrides `noise` when present (so a reload
    /// is bitwise; absent in files written before it was saved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_param: Option<f64>,
    /// Column names written by [`crate::io::save_model`] (ignored here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    metadata: Option<serde_json::Value>,
}
