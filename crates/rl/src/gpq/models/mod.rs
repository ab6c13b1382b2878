//! The value models of GP-Q / GP-SARSA: the [`QModel`] interface the agent talks to, and its
//! implementations — [`svgp::SvgpQModel`] and [`dgp::DgpQModel`] (adapters of `gprl_gp`'s sparse
//! variational GP and deep GP), [`exact::ExactQModel`] (`gprl_gp`'s exact GP with fixed hyperparameters,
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
use faer::{Mat, MatRef};
use gprl_gp::model::sample_mvn;
use rand::RngCore;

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

/// One joint draw from `N(mean, cov)` through `gprl_gp`'s sampler
/// ([`gprl_gp::model::sample_mvn`], with its jitter ladder [`gprl_gp::linalg::JITTER_LADDER`]).
pub(crate) fn draw(mean: &[f64], cov: MatRef<'_, f64>, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
    let s = sample_mvn(mean, cov, 1, rng).map_err(gp_err)?;
    Ok(s.row(0).iter().copied().collect())
}

/// A draw from the prior of an unfitted model: independent N(0, `prior_var`) at the `n` inputs.
pub(crate) fn prior_draw(n: usize, prior_var: f64, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
    let c = Mat::from_fn(n, n, |i, j| if i == j { prior_var } else { 0.0 });
    draw(&vec![0.0; n], c.as_ref(), rng)
}

/// A `gprl_gp` error as this crate's.
pub(crate) fn gp_err(e: gprl_gp::GpError) -> RlError {
    RlError::Gp(e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn a_positive_definite_covariance_is_drawn_without_jitter() {
        // diag(4): gp's ladder starts at 0, so the draw is exactly 2 z (the old sampler always
        // added 1e-10 × the largest variance)
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let d = prior_draw(4, 4.0, &mut rng).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for v in d {
            let z: f64 = StandardNormal.sample(&mut rng);
            assert_eq!(v, 2.0 * z);
        }
    }

    #[test]
    fn a_singular_covariance_is_drawn_on_its_subspace() {
        // rank 1, v vᵀ with v = (1, 2): every draw is mean + t v (up to the 1e-8 jitter)
        let cov = Mat::from_fn(2, 2, |i, j| ((i + 1) * (j + 1)) as f64);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..20 {
            let s = draw(&[1.0, -1.0], cov.as_ref(), &mut rng).unwrap();
            assert!(((s[1] + 1.0) - 2.0 * (s[0] - 1.0)).abs() < 1e-3, "{s:?}");
        }
        let bad = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 3.0 });
        assert!(matches!(
            draw(&[0.0, 0.0], bad.as_ref(), &mut rng),
            Err(RlError::Gp(_))
        ));
    }
}
