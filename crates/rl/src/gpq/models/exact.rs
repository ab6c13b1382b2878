//! A small exact GP with fixed hyperparameters ([`ExactRbf`], `[agent.model] kind = "exact"`): a
//! dependency-free q model for small budgets and tests.

use super::{joint_draw, QModel};
use crate::error::{Result, RlError};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, Par, Side};
use rand::RngCore;

/// Exact GP regression with a fixed ARD-free squared-exponential kernel, constant zero mean and
/// fixed noise (Rasmussen & Williams, Algorithm 2.1). `step` does nothing (no hyperparameter
/// learning); the posterior is recomputed in `data_changed`. O(N^3) per refit: small budgets only.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ExactRbf {
    dim: usize,
    /// Lengthscale.
    pub lengthscale: f64,
    /// Signal variance.
    pub variance: f64,
    /// Noise variance.
    pub noise: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    alpha: Vec<f64>,
    #[serde(skip)]
    chol: Option<Mat<f64>>,
}

impl ExactRbf {
    /// New model (prior only until data arrives).
    pub fn new(dim: usize, lengthscale: f64, variance: f64, noise: f64) -> Self {
        Self {
            dim,
            lengthscale,
            variance,
            noise,
            x: Vec::new(),
            y: Vec::new(),
            alpha: Vec::new(),
            chol: None,
        }
    }
    /// The kernel k(a, b).
    fn k(&self, a: &[f64], b: &[f64]) -> f64 {
        let d2: f64 = a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
        self.variance * (-0.5 * d2 / (self.lengthscale * self.lengthscale)).exp()
    }
    /// Training points.
    fn n(&self) -> usize {
        self.x.len() / self.dim.max(1)
    }
    /// Mean vector and full covariance at the rows of `x`.
    fn posterior(&self, x: &[f64]) -> Result<(Vec<f64>, Mat<f64>)> {
        let d = self.dim;
        let m = x.len() / d;
        let kss = Mat::from_fn(m, m, |i, j| {
            self.k(&x[i * d..(i + 1) * d], &x[j * d..(j + 1) * d])
        });
        let n = self.n();
        let chol = match (&self.chol, n) {
            (Some(c), n) if n > 0 => c,
            _ => return Ok((vec![0.0; m], kss)),
        };
        let mut ks = Mat::from_fn(n, m, |i, j| {
            self.k(&self.x[i * d..(i + 1) * d], &x[j * d..(j + 1) * d])
        });
        let mean: Vec<f64> = (0..m)
            .map(|j| (0..n).map(|i| ks[(i, j)] * self.alpha[i]).sum())
            .collect();
        solve_lower_triangular_in_place(chol.as_ref(), ks.as_mut(), Par::Seq);
        let cov = Mat::from_fn(m, m, |i, j| {
            kss[(i, j)] - (0..n).map(|k| ks[(k, i)] * ks[(k, j)]).sum::<f64>()
        });
        Ok((mean, cov))
    }
}

impl QModel for ExactRbf {
    fn input_dim(&self) -> usize {
        self.dim
    }
    /// Fitted (conditioned) on the whole dataset in [`QModel::data_changed`].
    fn fits_whole_dataset(&self) -> bool {
        true
    }
    fn data_changed(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        let d = self.dim;
        let n = y.len();
        self.x = x.to_vec();
        self.y = y.to_vec();
        let kxx = Mat::from_fn(n, n, |i, j| {
            self.k(&x[i * d..(i + 1) * d], &x[j * d..(j + 1) * d])
                + if i == j { self.noise } else { 0.0 }
        });
        let llt = kxx.llt(Side::Lower).map_err(|_| RlError::NonFinite {
            what: "exact GP Gram matrix".into(),
        })?;
        let l = llt.L().to_owned();
        let mut a = Mat::from_fn(n, 1, |i, _| y[i]);
        solve_lower_triangular_in_place(l.as_ref(), a.as_mut(), Par::Seq);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            l.as_ref().transpose(),
            a.as_mut(),
            Par::Seq,
        );
        self.alpha = (0..n).map(|i| a[(i, 0)]).collect();
        self.chol = Some(l);
        Ok(())
    }
    fn step(&mut self, _x: &[f64], _y: &[f64], _n_total: usize) -> Result<f64> {
        Ok(f64::NAN)
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, c) = self.posterior(x)?;
        let v = (0..m.len()).map(|i| c[(i, i)].max(0.0)).collect();
        Ok((m, v))
    }
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        let (m, c) = self.posterior(x)?;
        joint_draw(&m, &c, rng)
    }
    fn set_lr(&mut self, _lr: f64) -> Result<()> {
        Ok(())
    }
    fn save(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(self)?)
    }
    fn load(&mut self, v: &serde_json::Value) -> Result<()> {
        let e: ExactRbf = serde_json::from_value(v.clone())?;
        if e.dim != self.dim {
            return Err(RlError::Checkpoint(format!(
                "exact GP input dim {} != {}",
                e.dim, self.dim
            )));
        }
        self.lengthscale = e.lengthscale;
        self.variance = e.variance;
        self.noise = e.noise;
        if e.y.is_empty() {
            return Ok(());
        }
        self.data_changed(&e.x, &e.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn exact_posterior_interpolates_and_draws_have_the_right_spread() {
        let mut m = ExactRbf::new(1, 0.5, 1.0, 1e-4);
        let x = [0.0, 1.0, 2.0];
        let y = [1.0, -1.0, 0.5];
        m.data_changed(&x, &y).unwrap();
        let (mu, var) = m.predict(&x).unwrap();
        for i in 0..3 {
            assert!((mu[i] - y[i]).abs() < 1e-3);
            assert!(var[i] < 1e-3);
        }
        let far = [10.0, 10.1];
        let (mu, var) = m.predict(&far).unwrap();
        assert!(mu[0].abs() < 1e-6 && (var[0] - 1.0).abs() < 1e-6);
        // Joint draws at two close points are strongly correlated (true joint, not independent).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (mut s01, mut s00) = (0.0, 0.0);
        for _ in 0..2000 {
            let s = m.sample_joint(&far, &mut rng).unwrap();
            s01 += s[0] * s[1];
            s00 += s[0] * s[0];
        }
        let corr = s01 / s00;
        assert!(corr > 0.9, "corr = {corr}");
        assert!((s00 / 2000.0 - 1.0).abs() < 0.1);
    }
}
