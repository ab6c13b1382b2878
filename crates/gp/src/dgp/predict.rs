//! Prediction: the `S`-component Gaussian mixture of the final layer (Salimbeni & Deisenroth
//! 2017, eq. 9) or mean propagation ([`super::DgpPrediction`]), per-layer curves, and the
//! [`GpModel`] implementation.

use faer::{Mat, MatRef};
use rand::rngs::StdRng;
use rand::{RngCore, SeedableRng};

use super::forward::{Hidden, Kzz};
use super::{DeepGp, DgpFactors, DgpPrediction};
use crate::error::{check_dim, Result};
use crate::likelihood::{gaussian_log_density, Likelihood};
use crate::model::GpModel;
use crate::svgp::UnitCache;

/// Per-sample final-layer `(means [S][N], variances [S][N])`.
pub type SampleMoments = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Per layer, per unit `(mean [N], variance [N])`.
pub type LayerCurves = Vec<Vec<(Vec<f64>, Vec<f64>)>>;

impl DeepGp {
    /// Per-sample final-layer means and variances `[S][N]` at `x` (marginal propagation with
    /// a fixed-seed RNG, so predictions are repeatable).
    pub fn predict_samples(&self, x: MatRef<'_, f64>) -> Result<SampleMoments> {
        let mut f = self.factor()?;
        self.predict_samples_with(&mut f, x)
    }

    /// [`DeepGp::predict_samples`] with precomputed factors (same numbers).
    pub fn predict_samples_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
    ) -> Result<SampleMoments> {
        self.check_factors(factors)?;
        let (s, hidden) = match self.config.prediction {
            DgpPrediction::MonteCarlo => (self.config.num_samples, Hidden::Sample),
            DgpPrediction::MeanPropagation => (1, Hidden::Mean),
        };
        let n = x.nrows();
        let nl = self.layers.len();
        let mut rng = StdRng::seed_from_u64(self.config.seed.wrapping_add(0x9e37));
        let mut means = vec![Vec::with_capacity(n); s];
        let mut vars = vec![Vec::with_capacity(n); s];
        let chunk = 512;
        let mut start = 0;
        let pass = &mut factors.pass;
        while start < n {
            let end = (start + chunk).min(n);
            let xc = x.subrows(start, end - start);
            self.forward(xc, s, pass, &mut rng, Kzz::Cached, hidden)?;
            let fc = &pass.caches[nl - 1][0];
            let bc = end - start;
            for k in 0..s {
                for r in 0..bc {
                    let src = if nl == 1 { r } else { k * bc + r };
                    means[k].push(fc.mean[src]);
                    vars[k].push(fc.var[src].max(0.0));
                }
            }
            start = end;
        }
        Ok((means, vars))
    }

    /// Mean and variance of the `S`-sample Gaussian mixture ([`GpModel::predict_f`]) with
    /// precomputed factors (same numbers).
    pub fn predict_f_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let (means, vars) = self.predict_samples_with(factors, x)?;
        Ok(mixture_moments(&means, &vars, x.nrows()))
    }

    /// Per-layer predictive (mean, variance) of every unit at `x`, each layer fed with its
    /// predecessor's *mean* (for plots of the layers, e.g. the thesis' figure B.7):
    /// `[layer][unit] -> (mean [N], var [N])`.
    pub fn predict_layers(&self, x: MatRef<'_, f64>) -> Result<LayerCurves> {
        check_dim(
            "DeepGp::predict_layers",
            "columns of x",
            self.layers[0][0].input_dim(),
            x.ncols(),
        )?;
        let mut input = x.to_owned();
        let mut out = Vec::with_capacity(self.layers.len());
        for units in &self.layers {
            let mut layer = Vec::with_capacity(units.len());
            let mut next = Mat::<f64>::zeros(x.nrows(), units.len());
            for (j, u) in units.iter().enumerate() {
                let mut c = UnitCache::default();
                u.forward(input.as_ref(), &mut c)?;
                for (i, &m) in c.mean.iter().enumerate() {
                    next[(i, j)] = m;
                }
                layer.push((c.mean.clone(), c.var.iter().map(|v| v.max(0.0)).collect()));
            }
            out.push(layer);
            input = next;
        }
        Ok(out)
    }
}

/// Mean and variance of the equal-weight mixture of `N(means[s][i], vars[s][i])`.
fn mixture_moments(means: &[Vec<f64>], vars: &[Vec<f64>], n: usize) -> (Vec<f64>, Vec<f64>) {
    let s = means.len() as f64;
    let mut mean = vec![0.0; n];
    let mut second = vec![0.0; n];
    for (m, v) in means.iter().zip(vars) {
        for i in 0..n {
            mean[i] += m[i] / s;
            second[i] += (v[i] + m[i] * m[i]) / s;
        }
    }
    let var = (0..n)
        .map(|i| (second[i] - mean[i] * mean[i]).max(0.0))
        .collect();
    (mean, var)
}

impl GpModel for DeepGp {
    fn input_dim(&self) -> usize {
        self.layers[0][0].input_dim()
    }

    /// Mean and variance of the `S`-sample Gaussian mixture.
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (means, vars) = self.predict_samples(x)?;
        Ok(mixture_moments(&means, &vars, x.nrows()))
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, v) = self.predict_f(x)?;
        Ok(self.likelihood.predict_mean_var(&m, &v))
    }

    /// Moments of the mixture of `S` joint Gaussians (hidden layers sampled jointly).
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        let n = x.nrows();
        let s = self.config.num_samples;
        let mut rng = StdRng::seed_from_u64(self.config.seed.wrapping_add(0x9e37));
        let mut mean = vec![0.0; n];
        let mut second = Mat::<f64>::zeros(n, n);
        let mut factors = self.factor()?;
        for _ in 0..s {
            let (m, c) = self.joint_final_gaussian(&mut factors, x, &mut rng)?;
            for j in 0..n {
                mean[j] += m[j] / s as f64;
                for i in 0..n {
                    second[(i, j)] += (c[(i, j)] + m[i] * m[j]) / s as f64;
                }
            }
        }
        let cov = Mat::from_fn(n, n, |i, j| second[(i, j)] - mean[i] * mean[j]);
        Ok((mean, cov))
    }

    /// `n` joint draws `[n, N]`, each propagated jointly through the layers.
    fn sample_f(&self, x: MatRef<'_, f64>, n: usize, rng: &mut dyn RngCore) -> Result<Mat<f64>> {
        let mut out = Mat::<f64>::zeros(n, x.nrows());
        let mut factors = self.factor()?;
        for k in 0..n {
            let d = self.sample_joint_with(&mut factors, x, rng)?;
            for (i, v) in d.into_iter().enumerate() {
                out[(k, i)] = v;
            }
        }
        Ok(out)
    }

    /// `Σ_i log (1/S) Σ_s N(y_i; μ_s, σ²_s + σ²_noise)` (the mixture's density).
    fn log_predictive_density(&self, x: MatRef<'_, f64>, y: &[f64]) -> Result<f64> {
        check_dim(
            "DeepGp::log_predictive_density",
            "len(y) vs rows of x",
            x.nrows(),
            y.len(),
        )?;
        let (means, vars) = self.predict_samples(x)?;
        let noise = self.noise();
        let s = means.len();
        let mut total = 0.0;
        for i in 0..y.len() {
            let lps: Vec<f64> = (0..s)
                .map(|k| gaussian_log_density(y[i], means[k][i], vars[k][i] + noise))
                .collect();
            let mx = lps.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            total += mx + (lps.iter().map(|v| (v - mx).exp()).sum::<f64>() / s as f64).ln();
        }
        Ok(total)
    }

    fn n_params(&self) -> usize {
        self.layers
            .iter()
            .flatten()
            .map(|u| u.n_params())
            .sum::<usize>()
            + self.likelihood.n_params()
    }

    fn params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.n_params());
        for u in self.layers.iter().flatten() {
            u.params_into(&mut p);
        }
        p.extend(self.likelihood.params());
        p
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_dim(
            "DeepGp::set_params",
            "number of parameters",
            self.n_params(),
            p.len(),
        )?;
        self.version += 1;
        let mut o = 0;
        for u in self.layers.iter_mut().flatten() {
            o += u.set_params_from(&p[o..]);
        }
        self.likelihood.set_params(&p[o..]);
        Ok(())
    }

    fn param_names(&self) -> Vec<String> {
        let mut n = Vec::new();
        for (l, units) in self.layers.iter().enumerate() {
            for (j, u) in units.iter().enumerate() {
                n.extend(u.param_names(&format!("layer{l}.unit{j}.")));
            }
        }
        n.extend(
            self.likelihood
                .param_names()
                .into_iter()
                .map(|s| format!("likelihood.{s}")),
        );
        n
    }
}
