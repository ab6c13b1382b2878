//! The Laplace posterior `φ | D ≈ N(φ_MAP, Σ_φ)`, `Σ_φ = (Σ_n J_nᵀ Λ J_n + P₀)⁻¹` (the
//! Gauss-Newton / generalised Gauss-Newton precision at the MAP; Immer et al. 2021), and the
//! linearised predictive `q(s' | s, a) = N(f_MAP(s, a), J Σ_φ Jᵀ + diag(σ²))`.

use gprl_gp::linalg::{Cholesky, Mat};
use serde::{Deserialize, Serialize};

use crate::data::check_len;
use crate::error::{ModelError, Result};
use crate::sim::Simulator;

use super::fit::{point_jacobian, precision, Linearisation};
use super::prior::ParamPrior;

/// A fitted SIM2GP posterior (what a model file stores besides its configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LaplacePosterior {
    /// `φ_MAP` (fitted coordinates).
    pub phi_map: Vec<f64>,
    /// `θ_MAP = θ(φ_MAP)` (physical parameters).
    pub theta_map: Vec<f64>,
    /// `Σ_φ` `[d_θ, d_θ]` row-major.
    pub cov: Vec<f64>,
    /// Noise variance `σ²` per output (`d_s`), the one the MAP and `Σ_φ` were computed with.
    pub noise_var: Vec<f64>,
    /// The objective `E(φ_MAP)`.
    pub objective: f64,
}

impl LaplacePosterior {
    /// `Σ_φ = H⁻¹` from the linearisation at `φ_MAP`; `H` not positive definite (a flat prior
    /// on a direction the data do not identify) is [`ModelError::NotPositiveDefinite`].
    pub(crate) fn new(
        prior: &ParamPrior,
        lin: &Linearisation,
        phi_map: Vec<f64>,
        noise_var: Vec<f64>,
        objective: f64,
    ) -> Result<Self> {
        let h = precision(lin, prior, &noise_var);
        let chol = Cholesky::factor_without_jitter(h.as_ref()).map_err(|_| {
            ModelError::NotPositiveDefinite {
                what: "SIM2GP Laplace precision Σ_n JᵀΛJ + P₀",
                jitter: 0.0,
            }
        })?;
        let inv = chol.inverse();
        let p = prior.dim();
        let cov = (0..p * p).map(|k| inv[(k / p, k % p)]).collect();
        Ok(Self {
            theta_map: prior.theta(&phi_map),
            phi_map,
            cov,
            noise_var,
            objective,
        })
    }

    /// `d_θ`.
    pub fn dim(&self) -> usize {
        self.phi_map.len()
    }

    /// `Σ_φ` as a matrix.
    pub fn cov_mat(&self) -> Mat<f64> {
        let p = self.dim();
        Mat::from_fn(p, p, |i, j| self.cov[i * p + j])
    }

    /// A lower Cholesky factor of `Σ_φ` (for sampling), with the jitter ladder.
    pub fn cov_factor(&self) -> Result<Mat<f64>> {
        let c = Cholesky::factor(self.cov_mat().as_ref()).map_err(|_| {
            ModelError::NotPositiveDefinite {
                what: "SIM2GP posterior covariance Σ_φ",
                jitter: gprl_gp::linalg::JITTER_LADDER[gprl_gp::linalg::JITTER_LADDER.len() - 1],
            }
        })?;
        Ok(c.into_l())
    }

    pub(crate) fn check(&self, p: usize, ds: usize) -> Result<()> {
        check_len("posterior φ_MAP [d_θ]", p, self.phi_map.len())?;
        check_len("posterior θ_MAP [d_θ]", p, self.theta_map.len())?;
        check_len("posterior Σ_φ [d_θ, d_θ]", p * p, self.cov.len())?;
        check_len("posterior noise_var [d_s]", ds, self.noise_var.len())?;
        crate::data::check_finite("posterior φ_MAP", &self.phi_map)?;
        crate::data::check_finite("posterior Σ_φ", &self.cov)?;
        crate::data::check_finite("posterior noise_var", &self.noise_var)?;
        if self.noise_var.iter().any(|&v| v <= 0.0) {
            return Err(ModelError::InvalidConfig {
                field: "noise_var",
                value: format!("{:?}", self.noise_var),
                reason: "must be positive",
            });
        }
        Ok(())
    }
}

/// Number of rows `K` of a batch, with every length checked before anything is allocated.
pub(crate) fn batch_len(
    ds: usize,
    da: usize,
    states: &[f64],
    actions: &[f64],
    out: &[(&'static str, usize, usize)],
) -> Result<usize> {
    let k = states.len() / ds.max(1);
    check_len("states [K, d_s]", k * ds, states.len())?;
    check_len("actions [K, d_a]", k * da, actions.len())?;
    for &(what, per_row, got) in out {
        check_len(what, k * per_row, got)?;
    }
    crate::data::check_finite("states", states)?;
    crate::data::check_finite("actions", actions)?;
    Ok(k)
}

/// The linearised predictive at a batch: `mean [K, d_s]`, `cov [K, d_s, d_s]`.
pub(crate) fn predict(
    sim: &dyn Simulator,
    prior: &ParamPrior,
    post: &LaplacePosterior,
    states: &[f64],
    actions: &[f64],
    mean: &mut [f64],
    cov: &mut [f64],
) -> Result<()> {
    let (ds, da, p) = (sim.state_dim(), sim.action_dim(), prior.dim());
    let k = batch_len(
        ds,
        da,
        states,
        actions,
        &[
            ("mean [K, d_s]", ds, mean.len()),
            ("cov [K, d_s, d_s]", ds * ds, cov.len()),
        ],
    )?;
    let chain = prior.chain(&post.theta_map);
    let mut jac = vec![0.0; ds * p];
    let mut js = vec![0.0; ds * p];
    for i in 0..k {
        point_jacobian(
            sim,
            &post.theta_map,
            &chain,
            &states[i * ds..(i + 1) * ds],
            &actions[i * da..(i + 1) * da],
            &mut mean[i * ds..(i + 1) * ds],
            &mut jac,
        )?;
        // JΣ then (JΣ)Jᵀ
        for r in 0..ds {
            for c in 0..p {
                js[r * p + c] = (0..p).map(|m| jac[r * p + m] * post.cov[m * p + c]).sum();
            }
        }
        let block = &mut cov[i * ds * ds..(i + 1) * ds * ds];
        for r in 0..ds {
            for c in 0..ds {
                let v: f64 = (0..p).map(|m| js[r * p + m] * jac[c * p + m]).sum();
                block[r * ds + c] = v + if r == c { post.noise_var[r] } else { 0.0 };
            }
        }
        // exactly symmetric (the two triangles differ by rounding otherwise)
        for r in 0..ds {
            for c in 0..r {
                let v = 0.5 * (block[r * ds + c] + block[c * ds + r]);
                block[r * ds + c] = v;
                block[c * ds + r] = v;
            }
        }
    }
    Ok(())
}

/// Check that a data set or a batch belongs to `sim`.
pub(crate) fn check_data(
    sim: &dyn crate::sim::Simulator,
    data: &crate::data::Transitions,
) -> Result<()> {
    crate::data::check_len("transitions state_dim", sim.state_dim(), data.state_dim)?;
    crate::data::check_len("transitions action_dim", sim.action_dim(), data.action_dim)?;
    data.validate()
}
