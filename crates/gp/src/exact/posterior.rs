//! Posterior predictions and the [`GpModel`] implementation.

use std::collections::BTreeMap;

use faer::{Mat, MatRef};

use super::{check_inputs, ExactGp};
use crate::error::Result;
use crate::likelihood::Likelihood;
use crate::linalg::mm_tn;
use crate::model::{FullCovPrediction, GpModel, Prediction};

impl ExactGp {
    /// `(m(X*) + K*ᵀ α, V = L⁻¹ K*)` with `K* = k(X, X*)`.
    fn cross(&self, xs: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        check_inputs("ExactGp::predict", xs, Some(self.x.ncols()))?;
        let post = self.posterior()?;
        let ks = self.kernel.k(self.x.as_ref(), xs)?;
        let mut mean = self.mean.eval(xs)?;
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
    fn kind(&self) -> &'static str {
        super::MODEL_TAG
    }

    fn input_dim(&self) -> usize {
        self.x.ncols()
    }

    /// `μ* = m(X*) + K*ᵀ (K + σ²I)⁻¹ r`, `σ²* = k** − ‖L⁻¹ K*‖²` (R&W eqs. 2.25–2.26, Alg. 2.1),
    /// clamped at 0.
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        let (mean, v) = self.cross(x)?;
        let kd = self.kernel.k_diag(x)?;
        let var = kd
            .iter()
            .enumerate()
            .map(|(j, k)| (k - v.col_as_slice(j).iter().map(|e| e * e).sum::<f64>()).max(0.0))
            .collect();
        Ok(Prediction { mean, var })
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        let f = self.predict_f(x)?;
        self.likelihood.predict_mean_var(f)
    }

    /// `Σ* = K** − Vᵀ V`, symmetrised.
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<FullCovPrediction> {
        let (mean, v) = self.cross(x)?;
        let mut cov = self.kernel.k(x, x)?;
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
        Ok(FullCovPrediction { mean, cov })
    }

    fn hyperparameters(&self) -> BTreeMap<String, f64> {
        self.hyperparameter_map()
    }

    fn n_params(&self) -> usize {
        self.kernel.n_params() + self.mean.n_params() + self.likelihood.n_params()
    }

    fn params(&self) -> Vec<f64> {
        self.params_vec()
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        self.set_params_checked("ExactGp::set_params", p)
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

    fn to_json(&self) -> Result<String> {
        self.to_json_impl()
    }

    fn from_json(json: &str) -> Result<Self> {
        Self::from_json_impl(json)
    }
}
