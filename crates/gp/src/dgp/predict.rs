//! Prediction: the `S`-component Gaussian mixture of the final layer (Salimbeni & Deisenroth
//! 2017, eq. 9) or mean propagation ([`super::DgpPrediction`]), per-layer curves, and the
//! [`GpModel`] implementation.

use std::collections::BTreeMap;

use faer::{Mat, MatRef};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::forward::{Hidden, Kzz};
use super::{DeepGp, DgpFactors, DgpPrediction};
use crate::error::{check_dim, Result};
use crate::likelihood::{gaussian_log_density, Likelihood};
use crate::model::{FullCovPrediction, GpModel, Prediction};
use crate::svgp::UnitCache;

impl DeepGp {
    fn check_x(&self, op: &'static str, x: MatRef<'_, f64>) -> Result<()> {
        check_dim(op, "columns of x", self.input_dim(), x.ncols())
    }

    /// The final layer's Gaussian at `x` for each of the `S` Monte Carlo draws through the
    /// hidden layers (marginal propagation with a fixed-seed RNG, so predictions are
    /// repeatable): one [`Prediction`] per draw.
    pub fn predict_samples(&self, x: MatRef<'_, f64>) -> Result<Vec<Prediction>> {
        self.check_x("DeepGp::predict_samples", x)?;
        let mut f = self.factor()?;
        self.predict_samples_with(&mut f, x)
    }

    /// [`DeepGp::predict_samples`] with precomputed factors (same numbers).
    pub fn predict_samples_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
    ) -> Result<Vec<Prediction>> {
        self.check_x("DeepGp::predict_samples_with", x)?;
        self.check_factors(factors)?;
        let (s, hidden) = match self.config.prediction {
            DgpPrediction::MonteCarlo => (self.config.num_samples, Hidden::Sample),
            DgpPrediction::MeanPropagation => (1, Hidden::Mean),
        };
        let n = x.nrows();
        let nl = self.layers.len();
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed.wrapping_add(0x9e37));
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
        Ok(means
            .into_iter()
            .zip(vars)
            .map(|(mean, var)| Prediction { mean, var })
            .collect())
    }

    /// Mean and variance of the `S`-sample Gaussian mixture ([`GpModel::predict_f`]) with
    /// precomputed factors (same numbers).
    pub fn predict_f_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
    ) -> Result<Prediction> {
        let samples = self.predict_samples_with(factors, x)?;
        Ok(mixture_moments(&samples, x.nrows()))
    }

    /// Per-layer predictive of every unit at `x`, each layer fed with its predecessor's *mean*
    /// (for plots of the layers, e.g. the thesis' figure B.7): `[layer][unit]`.
    pub fn predict_layers(&self, x: MatRef<'_, f64>) -> Result<Vec<Vec<Prediction>>> {
        self.check_x("DeepGp::predict_layers", x)?;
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
                layer.push(Prediction {
                    mean: c.mean.clone(),
                    var: c.var.iter().map(|v| v.max(0.0)).collect(),
                });
            }
            out.push(layer);
            input = next;
        }
        Ok(out)
    }
}

/// Mean and variance of the equal-weight mixture of `N(mean_s[i], var_s[i])`.
fn mixture_moments(samples: &[Prediction], n: usize) -> Prediction {
    let s = samples.len() as f64;
    let mut mean = vec![0.0; n];
    let mut second = vec![0.0; n];
    for p in samples {
        let (m, v) = (&p.mean, &p.var);
        for i in 0..n {
            mean[i] += m[i] / s;
            second[i] += (v[i] + m[i] * m[i]) / s;
        }
    }
    let var = (0..n)
        .map(|i| (second[i] - mean[i] * mean[i]).max(0.0))
        .collect();
    Prediction { mean, var }
}

impl GpModel for DeepGp {
    fn kind(&self) -> &'static str {
        super::io::MODEL_TAG
    }

    fn input_dim(&self) -> usize {
        self.layers[0][0].input_dim()
    }

    /// Mean and variance of the `S`-sample Gaussian mixture.
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        let samples = self.predict_samples(x)?;
        Ok(mixture_moments(&samples, x.nrows()))
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        let f = self.predict_f(x)?;
        self.likelihood.predict_mean_var(f)
    }

    /// Moments of the mixture of `S` joint Gaussians (hidden layers sampled jointly).
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<FullCovPrediction> {
        self.check_x("DeepGp::predict_f_full_cov", x)?;
        let n = x.nrows();
        let s = self.config.num_samples;
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed.wrapping_add(0x9e37));
        let mut mean = vec![0.0; n];
        let mut second = Mat::<f64>::zeros(n, n);
        let mut factors = self.factor()?;
        for _ in 0..s {
            let FullCovPrediction { mean: m, cov: c } =
                self.joint_final_gaussian(&mut factors, x, &mut rng)?;
            for j in 0..n {
                mean[j] += m[j] / s as f64;
                for i in 0..n {
                    second[(i, j)] += (c[(i, j)] + m[i] * m[j]) / s as f64;
                }
            }
        }
        let cov = Mat::from_fn(n, n, |i, j| second[(i, j)] - mean[i] * mean[j]);
        Ok(FullCovPrediction { mean, cov })
    }

    /// `n` joint draws `[n, N]`, each propagated jointly through the layers.
    fn sample_f(&self, x: MatRef<'_, f64>, n: usize, rng: &mut dyn RngCore) -> Result<Mat<f64>> {
        self.check_x("DeepGp::sample_f", x)?;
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
        let samples = self.predict_samples(x)?;
        let noise = self.noise();
        let s = samples.len();
        let mut total = 0.0;
        for (i, &yi) in y.iter().enumerate() {
            let lps: Vec<f64> = samples
                .iter()
                .map(|p| gaussian_log_density(yi, p.mean[i], p.var[i] + noise))
                .collect();
            let mx = lps.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            total += mx + (lps.iter().map(|v| (v - mx).exp()).sum::<f64>() / s as f64).ln();
        }
        Ok(total)
    }

    fn hyperparameters(&self) -> BTreeMap<String, f64> {
        self.hyperparameter_map()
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
        crate::error::check_finite("DeepGp::set_params", p.iter().copied())?;
        self.version += 1;
        let mut o = 0;
        for u in self.layers.iter_mut().flatten() {
            o += u.set_params_from(&p[o..])?;
        }
        self.likelihood.set_params(&p[o..])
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

    fn to_json(&self) -> Result<String> {
        self.to_json_impl()
    }

    fn from_json(json: &str) -> Result<Self> {
        Self::from_json_impl(json)
    }
}
