//! Negative log marginal likelihood and its gradient.

use faer::Mat;

use super::{ExactGp, Posterior};
use crate::error::Result;
use crate::likelihood::Likelihood;
use crate::linalg::Cholesky;

const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_8;

impl ExactGp {
    /// Negative log marginal likelihood at the current hyperparameters, nats summed over the data:
    /// `½ rᵀ K⁻¹ r + ½ log|K| + (N/2) log 2π`, `K = K_XX + σ²_n I` (+ jitter if one was needed),
    /// `r = y − m(X)` (R&W eq. 2.30).
    pub fn neg_log_marginal_likelihood(&self) -> Result<f64> {
        let p = self.posterior()?;
        Ok(nll_from(p, &self.residual()?))
    }

    /// Log marginal likelihood (`−` [`ExactGp::neg_log_marginal_likelihood`]).
    pub fn log_marginal_likelihood(&self) -> Result<f64> {
        Ok(-self.neg_log_marginal_likelihood()?)
    }

    /// The training objective and its gradient wrt the unconstrained parameters (order of
    /// [`crate::GpModel::param_names`]): NLL, with `∂NLL/∂K = ½ (K⁻¹ − α αᵀ)` (R&W eq. 5.9),
    /// `K⁻¹` from the Cholesky factor, pushed through the kernel's backward,
    /// `∂NLL/∂σ²_n = tr(∂NLL/∂K)`, `∂NLL/∂m(X) = −α`. Also refreshes the posterior cache.
    pub fn objective(&self) -> Result<(f64, Vec<f64>)> {
        let s2 = self.likelihood.variance();
        let mut k = self.kernel.k(self.x.as_ref(), self.x.as_ref())?;
        for i in 0..k.nrows() {
            k[(i, i)] += s2;
        }
        let chol = Cholesky::factor(k.as_ref())?;
        // back to K_XX (kept for the kernel's backward pass)
        for i in 0..k.nrows() {
            k[(i, i)] -= s2;
        }
        let r = self.residual()?;
        let alpha = chol.solve_vec(&r);
        let n = r.len();
        let post = Posterior { chol, alpha };
        let nll = nll_from(&post, &r);
        // G = ½ (K⁻¹ − α αᵀ), formed in place of K⁻¹
        let mut g: Mat<f64> = post.chol.inverse();
        let a = &post.alpha;
        let mut trace = 0.0;
        for j in 0..n {
            let aj = a[j];
            let col = g.col_as_slice_mut(j);
            for (i, v) in col.iter_mut().enumerate() {
                *v = 0.5 * (*v - a[i] * aj);
            }
            trace += col[j];
        }
        let nk = self.kernel.n_params();
        let nm = self.mean.n_params();
        let mut grad = vec![0.0; nk + nm + self.likelihood.n_params()];
        self.kernel.backward_with_k(
            self.x.as_ref(),
            self.x.as_ref(),
            k.as_ref(),
            g.as_ref(),
            &mut grad[..nk],
            None,
            None,
        )?;
        let dm: Vec<f64> = a.iter().map(|v| -v).collect();
        self.mean
            .backward(self.x.as_ref(), &dm, &mut grad[nk..nk + nm], None)?;
        if self.likelihood.trainable() {
            grad[nk + nm] = trace * self.likelihood.dvariance_dtheta();
        }
        let _ = self.cache.set(Ok(post));
        Ok((nll, grad))
    }

    /// Sets the unconstrained parameters to `p` (`ShapeMismatch` / `NonFinite` as
    /// [`crate::GpModel::set_params`]), then returns [`ExactGp::objective`].
    pub fn objective_at(&mut self, p: &[f64]) -> Result<(f64, Vec<f64>)> {
        self.set_params_checked("ExactGp::objective_at", p)?;
        self.objective()
    }
}

fn nll_from(p: &Posterior, r: &[f64]) -> f64 {
    let quad: f64 = r.iter().zip(&p.alpha).map(|(a, b)| a * b).sum();
    0.5 * quad + 0.5 * p.chol.log_det() + r.len() as f64 * HALF_LOG_2PI
}
