//! Posterior predictions and the [`GpModel`] implementation.

use faer::{Mat, MatRef};

use super::{check_inputs, ExactGp};
use crate::error::{check_dim, Result};
use crate::likelihood::Likelihood;
use crate::linalg::mm_tn;
use crate::model::GpModel;

impl ExactGp {
    /// `(m(X*) + K*ᵀ α, V = L⁻¹ K*)` with `K* = k(X, X*)`.
    fn cross(&self, xs: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        check_inputs("ExactGp::predict", xs, Some(self.x.ncols()))?;
        let post = self.posterior()?;
        let ks = self.kernel.k(self.x.as_ref(), xs);
        let mut mean = self.mean.eval(xs);
        for (j, m) in mean.iter_mut().enumerate() {
            *m += ks
                .col_as_slice(j)
                .iter()
                .zip(&post.alpha)
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
        let mut v = ks;
        post.chol.solve_lower_in_place(v.as_mut());
        Ok((mean, v))
    }
}

impl GpModel for ExactGp {
    fn input_dim(&self) -> usize {
        self.x.ncols()
    }

    /// `μ* = m(X*) + K*ᵀ (K + σ²I)⁻¹ r`, `σ²* = k** − ‖L⁻¹ K*‖²` (R&W eqs. 2.25–2.26, Alg. 2.1),
    /// clamped at 0.
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (mean, v) = self.cross(x)?;
        let kd = self.kernel.k_diag(x);
        let var = kd
            .iter()
            .enumerate()
            .map(|(j, k)| (k - v.col_as_slice(j).iter().map(|e| e * e).sum::<f64>()).max(0.0))
            .collect();
        Ok((mean, var))
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, v) = self.predict_f(x)?;
        Ok(self.likelihood.predict_mean_var(&m, &v))
    }

    /// `Σ* = K** − Vᵀ V`, symmetrised.
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        let (mean, v) = self.cross(x)?;
        let mut cov = self.kernel.k(x, x);
        let vtv = mm_tn(v.as_ref(), v.as_ref());
        let n = cov.nrows();
        for j in 0..n {
            for i in 0..n {
                cov[(i, j)] -= vtv[(i, j)];
            }
        }
        for j in 0..n {
            for i in (j + 1)..n {
                let s = 0.5 * (cov[(i, j)] + cov[(j, i)]);
                cov[(i, j)] = s;
                cov[(j, i)] = s;
            }
        }
        Ok((mean, cov))
    }

    fn n_params(&self) -> usize {
        self.kernel.n_params() + self.mean.n_params() + self.likelihood.n_params()
    }

    fn params(&self) -> Vec<f64> {
        self.params_vec()
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_dim(
            "ExactGp::set_params",
            "number of parameters",
            self.n_params(),
            p.len(),
        )?;
        self.set_params_unchecked(p);
        Ok(())
    }

    fn param_names(&self) -> Vec<String> {
        let mut n: Vec<String> = self
            .kernel
            .param_names()
            .into_iter()
            .map(|s| format!("kernel.{s}"))
            .collect();
        n.extend(
            self.mean
                .param_names()
                .into_iter()
                .map(|s| format!("mean.{s}")),
        );
        n.extend(
            self.likelihood
                .param_names()
                .into_iter()
                .map(|s| format!("likelihood.{s}")),
        );
        n
    }
}
