//! The exact-GP q model (`[agent.model] kind = "exact"`, [`ExactQModel`]): `gprl_gp`'s
//! [`ExactGp`] with fixed hyperparameters behind [`QModel`], for small budgets and tests.
//!
//! Kernel `σ² exp(−|z − z'|² / (2ℓ²))` (one lengthscale for every input), zero prior mean, fixed
//! Gaussian noise; no hyperparameter learning (`step` does nothing). The posterior is
//! conditioned on the whole dataset at every refit ([`QModel::data_changed`]; Rasmussen &
//! Williams, Algorithm 2.1, through [`ExactGp`]'s factor and jitter ladder). O(N³) per refit:
//! small budgets only. Until data arrives it is the prior.

use super::{draw, gp_err, QModel};
use crate::error::{Result, RlError};
use faer::MatRef;
use gprl_gp::{ExactGp, ExactGpSpec, GpModel, Kernel, KernelSpec, LikelihoodSpec, MeanSpec};
use rand::RngCore;

/// What a checkpoint holds: the hyperparameters and the data (the posterior is recomputed on
/// load). Checkpoints of the previous exact model (`ExactRbf`, which also stored `alpha`) load.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    dim: usize,
    lengthscale: f64,
    variance: f64,
    noise: f64,
    x: Vec<f64>,
    y: Vec<f64>,
}

/// An exact GP q model with fixed hyperparameters; see the module docs.
#[derive(Debug, Clone)]
pub struct ExactQModel {
    dim: usize,
    lengthscale: f64,
    variance: f64,
    noise: f64,
    /// The kernel, for the prior before data arrives.
    prior: Box<dyn Kernel>,
    /// The posterior once conditioned on data.
    gp: Option<ExactGp>,
}

impl ExactQModel {
    /// New model on `dim`-dimensional inputs with lengthscale, signal variance and noise
    /// variance (the prior until data arrives). Errors: a non-positive or non-finite value.
    pub fn new(dim: usize, lengthscale: f64, variance: f64, noise: f64) -> Result<Self> {
        // the kernel's and the noise's checks now rather than at the first refit
        let prior = Self::kernel_spec(dim, lengthscale, variance)
            .build()
            .map_err(gp_err)?;
        gprl_gp::Gaussian::with_lower_bound(noise, 0.0).map_err(gp_err)?;
        Ok(Self {
            dim,
            lengthscale,
            variance,
            noise,
            prior,
            gp: None,
        })
    }

    fn kernel_spec(dim: usize, lengthscale: f64, variance: f64) -> KernelSpec {
        KernelSpec::scaled_se(dim, lengthscale, variance)
    }

    /// The [`ExactGp`] parts: scaled SE kernel, zero mean, fixed noise (lower bound 0, so the
    /// noise is the configured value).
    fn spec(&self) -> ExactGpSpec {
        ExactGpSpec {
            kernel: Self::kernel_spec(self.dim, self.lengthscale, self.variance),
            mean: MeanSpec::Zero,
            likelihood: LikelihoodSpec::Gaussian {
                variance: self.noise,
                lower_bound: 0.0,
                trainable: false,
            },
        }
    }

    /// Lengthscale ℓ.
    pub fn lengthscale(&self) -> f64 {
        self.lengthscale
    }
    /// Signal variance σ².
    pub fn variance(&self) -> f64 {
        self.variance
    }
    /// Noise variance.
    pub fn noise(&self) -> f64 {
        self.noise
    }
    /// The conditioned GP (`None` before data arrives).
    pub fn gp(&self) -> Option<&ExactGp> {
        self.gp.as_ref()
    }

    /// `x` (row-major) as `[n, dim]`; a length that is not a multiple of `dim` is an error.
    fn mat<'a>(&self, what: &'static str, x: &'a [f64]) -> Result<MatRef<'a, f64>> {
        let d = self.dim.max(1);
        if x.len() % d != 0 {
            return Err(RlError::ShapeMismatch {
                what,
                expected: (x.len() / d + 1) * d,
                got: x.len(),
            });
        }
        Ok(MatRef::from_row_major_slice(x, x.len() / d, d))
    }
}

impl QModel for ExactQModel {
    fn input_dim(&self) -> usize {
        self.dim
    }
    /// Fitted (conditioned) on the whole dataset in [`QModel::data_changed`].
    fn fits_whole_dataset(&self) -> bool {
        true
    }
    fn data_changed(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        if y.is_empty() {
            self.gp = None;
            return Ok(());
        }
        let xm = self.mat("exact GP training inputs", x)?;
        self.gp = Some(ExactGp::from_spec(xm, y, &self.spec()).map_err(gp_err)?);
        Ok(())
    }
    fn step(&mut self, _x: &[f64], _y: &[f64], _n_total: usize) -> Result<f64> {
        Ok(f64::NAN)
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let xm = self.mat("exact GP inputs", x)?;
        match &self.gp {
            Some(g) => g.predict_f(xm).map(|p| (p.mean, p.var)).map_err(gp_err),
            None => Ok((
                vec![0.0; xm.nrows()],
                self.prior.k_diag(xm).map_err(gp_err)?,
            )),
        }
    }
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        let xm = self.mat("exact GP inputs", x)?;
        match &self.gp {
            Some(g) => {
                let s = g.sample_f(xm, 1, rng).map_err(gp_err)?;
                Ok(s.row(0).iter().copied().collect())
            }
            None => draw(
                &vec![0.0; xm.nrows()],
                self.prior.k(xm, xm).map_err(gp_err)?.as_ref(),
                rng,
            ),
        }
    }
    fn set_lr(&mut self, _lr: f64) -> Result<()> {
        Ok(())
    }
    fn save(&self) -> Result<serde_json::Value> {
        let (x, y) = match &self.gp {
            Some(g) => {
                let xm = g.x();
                let x = (0..xm.nrows())
                    .flat_map(|i| (0..xm.ncols()).map(move |j| xm[(i, j)]))
                    .collect();
                (x, g.y().to_vec())
            }
            None => (Vec::new(), Vec::new()),
        };
        Ok(serde_json::to_value(Saved {
            dim: self.dim,
            lengthscale: self.lengthscale,
            variance: self.variance,
            noise: self.noise,
            x,
            y,
        })?)
    }
    fn load(&mut self, v: &serde_json::Value) -> Result<()> {
        let s: Saved = serde_json::from_value(v.clone())?;
        if s.dim != self.dim {
            return Err(RlError::Checkpoint(format!(
                "exact GP input dim {} != {}",
                s.dim, self.dim
            )));
        }
        if s.x.len() != s.y.len() * s.dim {
            return Err(RlError::Checkpoint(format!(
                "exact GP data: {} inputs for {} targets of dimension {}",
                s.x.len(),
                s.y.len(),
                s.dim
            )));
        }
        let mut m = ExactQModel::new(s.dim, s.lengthscale, s.variance, s.noise)?;
        m.data_changed(&s.x, &s.y)?;
        *self = m;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use rand::SeedableRng;

    /// The previous exact model's algebra (`ExactRbf`, R&W Algorithm 2.1 in plain loops):
    /// mean and full covariance at the rows of `xs`.
    fn reference(
        x: &[f64],
        y: &[f64],
        xs: &[f64],
        d: usize,
        (ls, var, noise): (f64, f64, f64),
    ) -> (Vec<f64>, Mat<f64>) {
        let k = |a: &[f64], b: &[f64]| {
            let d2: f64 = a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
            var * (-0.5 * d2 / (ls * ls)).exp()
        };
        let (n, m) = (y.len(), xs.len() / d);
        let row = |v: &[f64], i: usize| v[i * d..(i + 1) * d].to_vec();
        let kxx = Mat::from_fn(n, n, |i, j| {
            k(&row(x, i), &row(x, j)) + if i == j { noise } else { 0.0 }
        });
        let l = gprl_gp::linalg::Cholesky::factor_without_jitter(kxx.as_ref()).unwrap();
        let alpha = l.solve_vec(y);
        let mut ks = Mat::from_fn(n, m, |i, j| k(&row(x, i), &row(xs, j)));
        let mean = (0..m)
            .map(|j| (0..n).map(|i| ks[(i, j)] * alpha[i]).sum())
            .collect();
        l.solve_lower_in_place(ks.as_mut());
        let cov = Mat::from_fn(m, m, |i, j| {
            k(&row(xs, i), &row(xs, j)) - (0..n).map(|q| ks[(q, i)] * ks[(q, j)]).sum::<f64>()
        });
        (mean, cov)
    }

    #[test]
    fn matches_the_previous_exact_model_on_a_fixed_dataset() {
        let d = 2;
        let hyp = (0.7, 1.3, 0.05);
        let x: Vec<f64> = (0..24)
            .map(|i| ((i * 37 % 17) as f64) / 8.0 - 1.0)
            .collect();
        let y: Vec<f64> = (0..12).map(|i| (i as f64 * 0.9).sin()).collect();
        let xs: Vec<f64> = (0..10).map(|i| (i as f64) / 5.0 - 1.0).collect();
        let mut m = ExactQModel::new(d, hyp.0, hyp.1, hyp.2).unwrap();
        m.data_changed(&x, &y).unwrap();
        let (mu, var) = m.predict(&xs).unwrap();
        let (mu_ref, cov_ref) = reference(&x, &y, &xs, d, hyp);
        for i in 0..5 {
            assert!((mu[i] - mu_ref[i]).abs() < 1e-10, "{} {}", mu[i], mu_ref[i]);
            assert!((var[i] - cov_ref[(i, i)].max(0.0)).abs() < 1e-10);
        }
        let xm = MatRef::from_row_major_slice(&xs, 5, d);
        let cov = m.gp().unwrap().predict_f_full_cov(xm).unwrap().cov;
        for i in 0..5 {
            for j in 0..5 {
                assert!((cov[(i, j)] - cov_ref[(i, j)]).abs() < 1e-10);
            }
        }
        // a checkpoint reloads to the same predictions, bit for bit
        let mut back = ExactQModel::new(d, 1.0, 1.0, 1.0).unwrap();
        back.load(&m.save().unwrap()).unwrap();
        assert_eq!(back.predict(&xs).unwrap(), (mu, var));
        assert_eq!(back.lengthscale(), 0.7);
        // a checkpoint of the previous model (with `alpha`) loads too
        let mut old = m.save().unwrap();
        old["alpha"] = serde_json::json!(vec![0.0; 12]);
        back.load(&old).unwrap();
        // bad checkpoints and inputs are errors
        let mut bad = m.save().unwrap();
        bad["dim"] = serde_json::json!(3);
        assert!(matches!(back.load(&bad), Err(RlError::Checkpoint(_))));
        bad["dim"] = serde_json::json!(2);
        bad["y"] = serde_json::json!([1.0]);
        assert!(matches!(back.load(&bad), Err(RlError::Checkpoint(_))));
        assert!(matches!(
            m.predict(&[0.0; 3]),
            Err(RlError::ShapeMismatch { .. })
        ));
        assert!(ExactQModel::new(2, 0.5, 1.0, 0.0).is_err());
        assert!(ExactQModel::new(2, -0.5, 1.0, 0.1).is_err());
    }

    #[test]
    fn exact_posterior_interpolates_and_draws_have_the_right_spread() {
        let mut m = ExactQModel::new(1, 0.5, 1.0, 1e-4).unwrap();
        // the prior before data: zero mean, the signal variance, correlated draws
        let (mu, var) = m.predict(&[0.0, 0.1]).unwrap();
        assert_eq!((mu, var), (vec![0.0; 2], vec![1.0; 2]));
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
        // no data again: the prior
        m.data_changed(&[], &[]).unwrap();
        assert!(m.gp().is_none());
    }
}
