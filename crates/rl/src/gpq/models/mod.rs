//! The value models of GP-Q / GP-SARSA: the [`QModel`] interface the agent talks to, and its
//! implementations — [`svgp::SvgpQModel`] and [`dgp::DgpQModel`] (adapters of `gprl_gp`'s sparse
//! variational GP and deep GP), [`exact::ExactRbf`] (a small exact GP with fixed hyperparameters,
//! for small budgets and tests) — and [`build`], which builds the model a config names.
//!
//! GP-Q talks to its model through [`QModel`]: one Adam step on a minibatch (warm-started, the
//! state persists across refits), marginal predictions, and joint posterior draws at a handful of
//! inputs (the actions of one state, for Thompson sampling).

pub mod build;
pub mod dgp;
pub mod exact;
pub mod svgp;

use crate::error::{Result, RlError};
use faer::{Mat, Side};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};

/// An action-value model q(z), z = encoded (state, action), rows of `x` are inputs `[n, dim]`.
pub trait QModel: Send {
    /// Input dimension.
    fn input_dim(&self) -> usize;
    /// The dataset changed (called once per refit before the steps, with the whole dataset).
    fn data_changed(&mut self, _x: &[f64], _y: &[f64]) -> Result<()> {
        Ok(())
    }
    /// Whether the model is fitted to the whole dataset at every refit (from
    /// [`QModel::data_changed`], as an exact GP is) rather than only to the minibatches of its
    /// steps: with `targets = "refit"` every datum's target is then recomputed before a refit,
    /// not only the minibatches'. Default `false`.
    fn fits_whole_dataset(&self) -> bool {
        false
    }
    /// One optimiser step on a minibatch (`n_total` = dataset size, for the ELBO's scaling);
    /// returns the objective that was minimised (negative ELBO / negative MLL), or NaN if none.
    fn step(&mut self, x: &[f64], y: &[f64], n_total: usize) -> Result<f64>;
    /// Marginal posterior of the latent q at each row: (means, variances).
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)>;
    /// One draw from the joint posterior of the latent q at the rows of `x`.
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>>;
    /// Set the optimiser's learning rate (lr decay); an error if the model refuses it (not
    /// positive and finite).
    fn set_lr(&mut self, lr: f64) -> Result<()>;
    /// Serialise.
    fn save(&self) -> Result<serde_json::Value>;
    /// Restore from [`QModel::save`].
    fn load(&mut self, v: &serde_json::Value) -> Result<()>;
}

/// Draw `mean + L z` with `L L^T = cov + jitter` (jitter escalates 1e-10 .. 1e-4 relative).
pub fn joint_draw(mean: &[f64], cov: &Mat<f64>, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
    let n = mean.len();
    let scale = (0..n).map(|i| cov[(i, i)].abs()).fold(1e-12, f64::max);
    for jit in [1e-10, 1e-8, 1e-6, 1e-4] {
        let c = Mat::from_fn(n, n, |i, j| {
            cov[(i, j)] + if i == j { jit * scale } else { 0.0 }
        });
        if let Ok(llt) = c.llt(Side::Lower) {
            let l = llt.L();
            let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut *rng)).collect();
            return Ok((0..n)
                .map(|i| mean[i] + (0..=i).map(|k| l[(i, k)] * z[k]).sum::<f64>())
                .collect());
        }
    }
    Err(RlError::NonFinite {
        what: "posterior covariance (not positive definite)".into(),
    })
}

/// A draw from the prior of an unfitted model: independent N(0, `prior_var`) at the `n` inputs.
pub(crate) fn prior_draw(n: usize, prior_var: f64, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
    let c = Mat::from_fn(n, n, |i, j| if i == j { prior_var } else { 0.0 });
    joint_draw(&vec![0.0; n], &c, rng)
}

/// A `gprl_gp` error as this crate's.
pub(crate) fn gp_err(e: gprl_gp::GpError) -> RlError {
    RlError::Gp(e.to_string())
}
