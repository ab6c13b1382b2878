//! The interface shared by every GP model ([`crate::exact::ExactGp`], SVGP, deep GP).
//!
//! The training objective (negative log marginal likelihood for the exact GP, negative ELBO for
//! the variational models) and its inputs (full data or minibatches, Monte Carlo samples) differ
//! per model, so it is *not* part of this trait: each model has its own `objective`/`fit`.
//! What they share is prediction, joint sampling (for Thompson sampling) and a flat vector of
//! unconstrained parameters so that generic optimisers ([`crate::optim`]) can drive them.
//!
//! This module sits below the models: it knows none of them. Loading a saved model of any kind
//! ([`crate::io::load_model`]) lives above them, in [`crate::io`].

use faer::{Mat, MatRef};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{GpError, Result};
pub use crate::likelihood::gaussian_log_density;
use crate::linalg::Cholesky;

/// A fitted (or fittable) GP regression model. Inputs `x: [N, D]`, one point per row.
pub trait GpModel {
    /// Input dimension D.
    fn input_dim(&self) -> usize;

    /// Predictive mean and marginal variance of the latent function `f` at `x` (length N each).
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)>;

    /// Predictive mean and variance of observations `y = f + noise` (the likelihood's
    /// `predict_mean_var` applied to [`GpModel::predict_f`]).
    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)>;

    /// Predictive mean `[N]` and full covariance `[N, N]` of `f` at `x`.
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)>;

    /// `n` joint draws of `f` at the rows of `x`, returned as `[n, N]` (one draw per row).
    /// The default draws from the Gaussian of [`GpModel::predict_f_full_cov`] via
    /// [`sample_mvn`]; models whose predictive is not Gaussian (deep GP) override it.
    fn sample_f(&self, x: MatRef<'_, f64>, n: usize, rng: &mut dyn RngCore) -> Result<Mat<f64>> {
        let (mean, cov) = self.predict_f_full_cov(x)?;
        sample_mvn(&mean, cov.as_ref(), n, rng)
    }

    /// Sum over points of `log p(y_i | x_i)` under the marginal Gaussian predictive
    /// `N(y; μ_y, σ²_y)` from [`GpModel::predict_y`] (nats). Models with a non-Gaussian
    /// predictive (deep GP mixture) override it.
    fn log_predictive_density(&self, x: MatRef<'_, f64>, y: &[f64]) -> Result<f64> {
        crate::error::check_dim(
            "log_predictive_density",
            "len(y) vs rows of x",
            x.nrows(),
            y.len(),
        )?;
        let (m, v) = self.predict_y(x)?;
        Ok(y.iter()
            .zip(m.iter().zip(&v))
            .map(|(&yi, (&mi, &vi))| gaussian_log_density(yi, mi, vi))
            .sum())
    }

    /// Number of unconstrained parameters.
    fn n_params(&self) -> usize;
    /// Unconstrained parameters, flat, in the order of [`GpModel::param_names`].
    fn params(&self) -> Vec<f64>;
    /// Sets all unconstrained parameters; `ShapeMismatch` if the length is wrong.
    fn set_params(&mut self, p: &[f64]) -> Result<()>;
    /// Names of the parameters, e.g. `"kernel.variance"`, `"likelihood.variance"`.
    fn param_names(&self) -> Vec<String>;
}

/// `n` draws from `N(mean, cov)` as rows of an `[n, N]` matrix: `mean + L z`, `L` the Cholesky
/// factor of `cov` with the jitter ladder of [`crate::linalg::JITTER_LADDER`].
pub fn sample_mvn(
    mean: &[f64],
    cov: MatRef<'_, f64>,
    n: usize,
    rng: &mut dyn RngCore,
) -> Result<Mat<f64>> {
    let dim = mean.len();
    if cov.nrows() != dim || cov.ncols() != dim {
        return Err(GpError::ShapeMismatch {
            op: "sample_mvn",
            expected: format!("covariance [{dim}, {dim}]"),
            got: format!("[{}, {}]", cov.nrows(), cov.ncols()),
        });
    }
    let chol = Cholesky::factor(cov)?;
    // Z: [N, n] standard normals, drawn draw-by-draw so a draw does not depend on N's layout
    let mut z = Mat::<f64>::zeros(dim, n);
    for s in 0..n {
        for v in z.col_as_slice_mut(s) {
            *v = StandardNormal.sample(rng);
        }
    }
    let lz = crate::linalg::mm(chol.l(), z.as_ref());
    Ok(Mat::from_fn(n, dim, |s, i| mean[i] + lz[(i, s)]))
}
