//! The fitted state a GP dynamics model, its mean model and its samples share, and the argument
//! checks of every entry point.

use gprl_gp::linalg::Cholesky;

use crate::data::{check_finite, check_len, Transitions};
use crate::error::Result;

/// The fitted state of one output GP (standardised units).
#[derive(Clone, Debug)]
pub(crate) struct OutputGp {
    /// ARD lengthscales `ℓ` (`D`).
    pub(crate) lengthscales: Vec<f64>,
    /// Kernel variance `s²`.
    pub(crate) signal_var: f64,
    /// Noise variance `σ²`.
    pub(crate) noise_var: f64,
    /// Training inputs divided by the lengthscales, `[M, D]`.
    pub(crate) xl: Vec<f64>,
    /// Standardised targets `[M]`.
    pub(crate) y: Vec<f64>,
    /// `(K + σ² I)⁻¹ y`.
    pub(crate) alpha: Vec<f64>,
    /// Cholesky factor of `K + σ² I`.
    pub(crate) chol: Cholesky,
}

/// Everything a fitted model, its mean model and its samples share.
#[derive(Clone, Debug)]
pub(crate) struct GpFit {
    pub(crate) x_scale: Standardiser,
    pub(crate) y_scale: Standardiser,
    /// Training points `M`.
    pub(crate) m: usize,
    /// Input width `D`.
    pub(crate) dim: usize,
    pub(crate) outputs: Vec<OutputGp>,
    pub(crate) encoding: crate::data::Encoding,
}

/// Per-column standardisation `z = (x − mean) / std` (a column with `std < 1e-12` keeps
/// `std = 1`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Standardiser {
    pub(crate) mean: Vec<f64>,
    pub(crate) std: Vec<f64>,
}

impl Standardiser {
    /// A model file's standardiser over `dim` columns: sizes, finite means, positive stds.
    pub(crate) fn check_file(&self, what: &'static str, dim: usize) -> Result<()> {
        check_len(what, dim, self.mean.len())?;
        check_len(what, dim, self.std.len())?;
        check_finite(what, &self.mean)?;
        if self.std.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(crate::ModelError::InvalidConfig {
                field: what,
                value: format!("{:?}", self.std),
                reason: "standard deviations must be positive and finite",
            });
        }
        Ok(())
    }

    /// Column means and (population) standard deviations of `x` (`[N, dim]`, `N ≥ 1`).
    pub(crate) fn fit(x: &[f64], dim: usize) -> Self {
        let n = (x.len() / dim.max(1)).max(1) as f64;
        let mut mean = vec![0.0; dim];
        let mut var = vec![0.0; dim];
        for row in x.chunks_exact(dim) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v / n;
            }
        }
        for row in x.chunks_exact(dim) {
            for ((s, v), m) in var.iter_mut().zip(row).zip(&mean) {
                *s += (v - m) * (v - m) / n;
            }
        }
        let std = var
            .into_iter()
            .map(|v| if v.sqrt() > 1e-12 { v.sqrt() } else { 1.0 })
            .collect();
        Self { mean, std }
    }

    /// Standardise one row in place.
    #[inline]
    pub(crate) fn apply(&self, row: &mut [f64]) {
        for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
            *v = (*v - m) / s;
        }
    }

    /// Standardise every row of `x` (`[N, dim]`) in place.
    pub(crate) fn apply_rows(&self, x: &mut [f64]) {
        for row in x.chunks_exact_mut(self.mean.len()) {
            self.apply(row);
        }
    }
}

/// Shapes of a [`DynamicsModel::predict`] call and finite inputs.
pub(crate) fn check_predict_args(
    enc: &crate::data::Encoding,
    states: &[f64],
    actions: &[f64],
    mean: &[f64],
    cov: &[f64],
) -> Result<usize> {
    let (ds, da) = (enc.state_dim, enc.action_dim);
    let k = states.len() / ds;
    check_len("states [K, d_s]", k * ds, states.len())?;
    check_len("actions [K, d_a]", k * da, actions.len())?;
    check_len("mean [K, d_s]", k * ds, mean.len())?;
    check_len("cov [K, d_s, d_s]", k * ds * ds, cov.len())?;
    check_finite("states", states)?;
    check_finite("actions", actions)?;
    Ok(k)
}

/// Dimensions of a data set against the encoding.
pub(crate) fn check_data_dims(enc: &crate::data::Encoding, data: &Transitions) -> Result<()> {
    check_len("data state_dim", enc.state_dim, data.state_dim)?;
    check_len("data action_dim", enc.action_dim, data.action_dim)
}

/// Shapes of a [`gprl_control::dynamics::StateModel::predict`] call; returns `K`.
pub(crate) fn check_state_model_args(
    ds: usize,
    da: usize,
    states: &[f64],
    actions: &[f64],
    next: &[f64],
) -> gprl_control::Result<usize> {
    let k = states.len() / ds;
    let check = |op: &'static str, expected: usize, got: usize| {
        if expected == got {
            Ok(())
        } else {
            Err(gprl_control::ControlError::ShapeMismatch { op, expected, got })
        }
    };
    check("states [K, d_s]", k * ds, states.len())?;
    check("actions [K, d_a]", k * da, actions.len())?;
    check("next [K, d_s]", k * ds, next.len())?;
    Ok(k)
}
