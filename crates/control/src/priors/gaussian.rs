//! Multivariate normal search distribution `N(μ, Σ)` over a flat vector (black-box optimisation,
//! episodic policy search over feature weights). M-step: weighted mean and biased weighted
//! covariance (`ppi/policies.py::m_projection`), diagonal when `diagonal` is set (CEM); when the
//! fitted covariance is not positive definite the old one is kept and `1e-6 I` added.

use faer::Mat;
use gprl_gp::linalg::Cholesky;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::error::{ControlError, Result};

/// Jitter added to the previous covariance when an M-step's fit fails (`SIGMA_MIN` in the
/// reference code).
pub const MSTEP_JITTER: f64 = 1e-6;

/// `N(μ, Σ)` with a cached Cholesky factor.
#[derive(Debug, Clone)]
pub struct Gaussian {
    /// Mean, length n.
    pub mean: Vec<f64>,
    /// Covariance `[n, n]`.
    pub cov: Mat<f64>,
    chol: Mat<f64>,
    cov_init: Mat<f64>,
    /// Keep only the diagonal of fitted covariances.
    pub diagonal: bool,
}

impl Gaussian {
    /// `N(mean, var · I)`.
    pub fn isotropic(mean: Vec<f64>, var: f64, diagonal: bool) -> Result<Self> {
        let n = mean.len();
        let cov = Mat::from_fn(n, n, |i, j| if i == j { var } else { 0.0 });
        Self::new(mean, cov, diagonal)
    }

    /// `N(mean, cov)`; errors when `cov` is not positive definite or shapes disagree.
    pub fn new(mean: Vec<f64>, cov: Mat<f64>, diagonal: bool) -> Result<Self> {
        if cov.nrows() != mean.len() || cov.ncols() != mean.len() {
            return Err(ControlError::ShapeMismatch {
                op: "Gaussian::new",
                expected: mean.len(),
                got: cov.nrows(),
            });
        }
        let chol = Cholesky::factor_without_jitter(cov.as_ref())
            .map_err(ControlError::factor("Gaussian covariance"))?
            .into_l();
        Ok(Self {
            mean,
            cov_init: cov.clone(),
            cov,
            chol,
            diagonal,
        })
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// One draw `μ + L z` into `out` (length n), using `z` (length n) as scratch.
    pub fn sample_into<R: Rng>(&self, rng: &mut R, out: &mut [f64], z: &mut [f64]) {
        let n = self.dim();
        for zi in z.iter_mut().take(n) {
            *zi = rng.sample(StandardNormal);
        }
        for i in 0..n {
            let mut s = self.mean[i];
            for j in 0..=i {
                s += self.chol[(i, j)] * z[j];
            }
            out[i] = s;
        }
    }

    /// Weighted M-step on `samples` (`[K, n]` row-major) with normalised weights `w`. Returns
    /// `true` when the covariance fit failed and the jitter fallback was used.
    pub fn m_step(&mut self, samples: &[f64], w: &[f64], update_cov: bool) -> bool {
        let n = self.dim();
        let (mean, cov) = weighted_moments(samples, w, n, self.diagonal);
        self.mean = mean;
        if !update_cov {
            return false;
        }
        match Cholesky::factor_without_jitter(cov.as_ref()) {
            Ok(c) => {
                self.cov = cov;
                self.chol = c.into_l();
                false
            }
            Err(_) => {
                for i in 0..n {
                    self.cov[(i, i)] += MSTEP_JITTER;
                }
                if let Ok(c) = Cholesky::factor_without_jitter(self.cov.as_ref()) {
                    self.chol = c.into_l();
                }
                true
            }
        }
    }

    /// Restore the initial covariance (CEM restarts its covariance in every MPC step).
    pub fn reset_covariance(&mut self) {
        self.cov = self.cov_init.clone();
        if let Ok(c) = Cholesky::factor_without_jitter(self.cov.as_ref()) {
            self.chol = c.into_l();
        }
    }
}

/// Weighted mean `Σ w_k x_k` and biased weighted covariance `Σ w_k (x_k − μ)(x_k − μ)ᵀ`
/// (symmetrised; diagonal only when `diagonal`), for `samples` `[K, n]` row-major.
pub fn weighted_moments(
    samples: &[f64],
    w: &[f64],
    n: usize,
    diagonal: bool,
) -> (Vec<f64>, Mat<f64>) {
    let k = w.len();
    let mut mean = vec![0.0; n];
    for s in 0..k {
        let x = &samples[s * n..(s + 1) * n];
        for i in 0..n {
            mean[i] += w[s] * x[i];
        }
    }
    let mut cov = Mat::<f64>::zeros(n, n);
    for s in 0..k {
        if w[s] == 0.0 {
            continue;
        }
        let x = &samples[s * n..(s + 1) * n];
        for i in 0..n {
            let di = x[i] - mean[i];
            if diagonal {
                cov[(i, i)] += w[s] * di * di;
            } else {
                for j in 0..=i {
                    cov[(i, j)] += w[s] * di * (x[j] - mean[j]);
                }
            }
        }
    }
    if !diagonal {
        for i in 0..n {
            for j in 0..i {
                cov[(j, i)] = cov[(i, j)];
            }
        }
    }
    (mean, cov)
}
