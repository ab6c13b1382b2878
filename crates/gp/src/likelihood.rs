//! Likelihoods `p(y | f)`. [`Gaussian`] has closed forms for everything (GPflow
//! `gpflow.likelihoods.Gaussian`, GPyTorch `GaussianLikelihood`); the [`Likelihood`] trait is the
//! interface variational models use for others.

use serde::{Deserialize, Serialize};

use crate::error::{check_dim, check_finite, GpError, Result};
use crate::optim::Transform;
use crate::prediction::Prediction;

/// Value and gradients of `Σ_i E_{q(f_i) = N(mean_i, var_i)}[log p(y_i | f_i)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct VariationalExpectations {
    /// The sum over points (nats).
    pub value: f64,
    /// `∂value/∂mean_i`.
    pub d_mean: Vec<f64>,
    /// `∂value/∂var_i`.
    pub d_var: Vec<f64>,
    /// `∂value/∂θ` for the likelihood's unconstrained parameters (len `n_params`).
    pub d_params: Vec<f64>,
}

/// An observation model `p(y | f)` with unconstrained parameters. Every method checks the
/// lengths it is given and returns [`GpError::ShapeMismatch`] (never panics, never truncates).
pub trait Likelihood: Send + Sync + std::fmt::Debug {
    /// Number of (trainable) unconstrained parameters.
    fn n_params(&self) -> usize;
    /// Unconstrained parameters.
    fn params(&self) -> Vec<f64>;
    /// Sets the unconstrained parameters; `ShapeMismatch` unless `p.len() == n_params()`,
    /// `NonFinite` if one is NaN or infinite (the likelihood is then unchanged).
    fn set_params(&mut self, p: &[f64]) -> Result<()>;
    /// Parameter names, e.g. `"variance"`.
    fn param_names(&self) -> Vec<String>;
    /// Constrained values, same order.
    fn natural_params(&self) -> Vec<f64>;
    /// `log p(y_i | f_i)` per point.
    fn log_prob(&self, f: &[f64], y: &[f64]) -> Result<Vec<f64>>;
    /// Predictive mean and variance of `y` given `f ~ N(mean, var)` per point.
    fn predict_mean_var(&self, f: Prediction) -> Result<Prediction>;
    /// `Σ_i E_{N(f_i; mean_i, var_i)}[log p(y_i | f_i)]` and its gradients (SVGP's ELBO data term).
    fn variational_expectations(
        &self,
        y: &[f64],
        mean: &[f64],
        var: &[f64],
    ) -> Result<VariationalExpectations>;
    /// Serialisable description.
    fn spec(&self) -> LikelihoodSpec;
    /// Boxed clone.
    fn boxed_clone(&self) -> Box<dyn Likelihood>;
}

impl Clone for Box<dyn Likelihood> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

fn default_lower_bound() -> f64 {
    Gaussian::DEFAULT_LOWER_BOUND
}

fn default_true() -> bool {
    true
}

/// Serialisable likelihood, e.g. `{"type":"Gaussian","variance":0.1}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum LikelihoodSpec {
    /// [`Gaussian`].
    Gaussian {
        /// Noise variance σ²_n (> `lower_bound`).
        variance: f64,
        /// Lower bound on σ²_n (default 1e-6, GPflow's default).
        #[serde(default = "default_lower_bound")]
        lower_bound: f64,
        /// Whether σ²_n is learned (default true); when false it has no parameter.
        #[serde(default = "default_true")]
        trainable: bool,
    },
}

impl LikelihoodSpec {
    /// Builds the likelihood.
    pub fn build(&self) -> Result<Box<dyn Likelihood>> {
        Ok(match self {
            LikelihoodSpec::Gaussian {
                variance,
                lower_bound,
                trainable,
            } => {
                let mut g = Gaussian::with_lower_bound(*variance, *lower_bound)?;
                g.set_trainable(*trainable);
                Box::new(g)
            }
        })
    }
}

/// Gaussian noise `y = f + ε`, `ε ~ N(0, σ²_n)`, with `σ²_n = lower_bound + softplus(θ)`
/// (GPflow's `Gaussian(variance_lower_bound=1e-6)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian {
    theta: f64,
    lower: f64,
    trainable: bool,
}

const T: Transform = Transform::Softplus;

impl Gaussian {
    /// GPflow's default lower bound on the noise variance.
    pub const DEFAULT_LOWER_BOUND: f64 = 1e-6;

    /// Learned noise with initial variance `variance` (> 1e-6).
    pub fn new(variance: f64) -> Result<Self> {
        Self::with_lower_bound(variance, Self::DEFAULT_LOWER_BOUND)
    }

    /// Learned noise with a custom lower bound (`0 <= lower_bound <= variance`). A variance equal
    /// to the bound (what an optimiser that drove the noise to its floor saves, since
    /// `lower + softplus(θ)` rounds to `lower`) maps to a very negative θ, so saved models reload.
    pub fn with_lower_bound(variance: f64, lower_bound: f64) -> Result<Self> {
        if !(lower_bound.is_finite() && lower_bound >= 0.0) {
            return Err(GpError::InvalidConfig {
                what: format!("noise lower bound must be >= 0, got {lower_bound}"),
            });
        }
        if !(variance.is_finite() && variance >= lower_bound && variance > 0.0) {
            return Err(GpError::InvalidConfig {
                what: format!(
                    "noise variance must be finite, positive and >= lower bound {lower_bound}, got {variance}"
                ),
            });
        }
        // The excess over the bound, kept strictly positive so that θ stays finite.
        let excess = (variance - lower_bound).max(variance * 1e-12);
        Ok(Self {
            theta: T.inverse(excess),
            lower: lower_bound,
            trainable: true,
        })
    }

    /// The noise variance σ²_n.
    pub fn variance(&self) -> f64 {
        self.lower + T.forward(self.theta)
    }

    /// Sets σ²_n (same validation as [`Gaussian::new`]).
    pub fn set_variance(&mut self, variance: f64) -> Result<()> {
        let g = Self::with_lower_bound(variance, self.lower)?;
        self.theta = g.theta;
        Ok(())
    }

    /// `dσ²_n/dθ`.
    pub fn dvariance_dtheta(&self) -> f64 {
        T.derivative(self.theta)
    }

    /// The lower bound on σ²_n.
    pub fn lower_bound(&self) -> f64 {
        self.lower
    }

    /// Whether σ²_n is a (trainable) parameter.
    pub fn trainable(&self) -> bool {
        self.trainable
    }

    /// Fixes (`false`) or frees (`true`) the noise variance.
    pub fn set_trainable(&mut self, trainable: bool) {
        self.trainable = trainable;
    }

    /// The unconstrained θ, trainable or not (saved so that a reload is bitwise).
    pub(crate) fn raw_param(&self) -> f64 {
        self.theta
    }

    /// Sets the unconstrained θ (`NonFinite` unless finite).
    pub(crate) fn set_raw_param(&mut self, theta: f64) -> Result<()> {
        check_finite("noise parameter", [theta])?;
        self.theta = theta;
        Ok(())
    }
}

impl Likelihood for Gaussian {
    fn n_params(&self) -> usize {
        usize::from(self.trainable)
    }
    fn params(&self) -> Vec<f64> {
        if self.trainable {
            vec![self.theta]
        } else {
            Vec::new()
        }
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_dim(
            "Gaussian::set_params",
            "number of parameters",
            self.n_params(),
            p.len(),
        )?;
        check_finite("Gaussian::set_params", p.iter().copied())?;
        if self.trainable {
            self.theta = p[0];
        }
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        if self.trainable {
            vec!["variance".into()]
        } else {
            Vec::new()
        }
    }
    fn natural_params(&self) -> Vec<f64> {
        if self.trainable {
            vec![self.variance()]
        } else {
            Vec::new()
        }
    }
    fn log_prob(&self, f: &[f64], y: &[f64]) -> Result<Vec<f64>> {
        check_dim("Gaussian::log_prob", "len(y) vs len(f)", f.len(), y.len())?;
        let v = self.variance();
        Ok(f.iter()
            .zip(y)
            .map(|(&fi, &yi)| gaussian_log_density(yi, fi, v))
            .collect())
    }
    fn predict_mean_var(&self, f: Prediction) -> Result<Prediction> {
        check_dim(
            "Gaussian::predict_mean_var",
            "len(var) vs len(mean)",
            f.mean.len(),
            f.var.len(),
        )?;
        let v = self.variance();
        let Prediction { mean, mut var } = f;
        for s in &mut var {
            *s += v;
        }
        Ok(Prediction { mean, var })
    }
    /// `Σ −½ log(2πσ²) − ½ ((y − m)² + v)/σ²` (GPflow `Gaussian.variational_expectations`).
    fn variational_expectations(
        &self,
        y: &[f64],
        mean: &[f64],
        var: &[f64],
    ) -> Result<VariationalExpectations> {
        let op = "Gaussian::variational_expectations";
        check_dim(op, "len(mean) vs len(y)", y.len(), mean.len())?;
        check_dim(op, "len(var) vs len(y)", y.len(), var.len())?;
        let s2 = self.variance();
        let n = y.len();
        let log2pis = (2.0 * std::f64::consts::PI * s2).ln();
        let mut value = 0.0;
        let mut dm = Vec::with_capacity(n);
        let mut dv = Vec::with_capacity(n);
        let mut ds2 = 0.0;
        for i in 0..n {
            let r = y[i] - mean[i];
            let q = r * r + var[i];
            value += -0.5 * log2pis - 0.5 * q / s2;
            dm.push(r / s2);
            dv.push(-0.5 / s2);
            ds2 += -0.5 / s2 + 0.5 * q / (s2 * s2);
        }
        let d_params = if self.trainable {
            vec![ds2 * self.dvariance_dtheta()]
        } else {
            Vec::new()
        };
        Ok(VariationalExpectations {
            value,
            d_mean: dm,
            d_var: dv,
            d_params,
        })
    }
    fn spec(&self) -> LikelihoodSpec {
        LikelihoodSpec::Gaussian {
            variance: self.variance(),
            lower_bound: self.lower,
            trainable: self.trainable,
        }
    }
    fn boxed_clone(&self) -> Box<dyn Likelihood> {
        Box::new(*self)
    }
}

/// `log N(y; m, v)`: the log density of a Gaussian with mean `m` and variance `v` at `y` (nats).
#[inline]
pub fn gaussian_log_density(y: f64, m: f64, v: f64) -> f64 {
    let d = y - m;
    -0.5 * ((2.0 * std::f64::consts::PI * v).ln() + d * d / v)
}

#[cfg(test)]
mod tests {

    #[test]
    fn variance_at_the_lower_bound_round_trips() {
        // An optimiser can drive softplus(θ) below the bound's ulp: lower + softplus(θ) == lower.
        let mut g = Gaussian::with_lower_bound(0.5, 1e-6).unwrap();
        g.set_params(&[-200.0]).unwrap();
        let v = g.variance();
        assert_eq!(v, 1e-6);
        let back =
            Gaussian::with_lower_bound(v, 1e-6).expect("a variance at the bound must reload");
        assert!((back.variance() - v).abs() <= 1e-18);
        assert!(back.params()[0].is_finite());
        assert!(Gaussian::with_lower_bound(0.9e-6, 1e-6).is_err());
        assert!(Gaussian::with_lower_bound(f64::NAN, 1e-6).is_err());
    }

    use super::*;

    #[test]
    fn gaussian_closed_forms_and_gradients() {
        let mut g = Gaussian::new(0.3).unwrap();
        assert!((g.variance() - 0.3).abs() < 1e-14);
        let y = [0.5, -1.0, 2.0];
        let m = [0.1, -0.7, 1.0];
        let v = [0.2, 0.05, 1.3];
        let ve = g.variational_expectations(&y, &m, &v).unwrap();
        // E[log N(y|f,s2)] equals log N(y|m,s2) − v/(2 s2)
        let lp = g.log_prob(&m, &y).unwrap();
        let expect: f64 = lp.iter().zip(&v).map(|(l, vi)| l - 0.5 * vi / 0.3).sum();
        assert!((ve.value - expect).abs() < 1e-12);
        let h = 1e-6;
        for i in 0..3 {
            let mut mp = m;
            mp[i] += h;
            let mut mm = m;
            mm[i] -= h;
            let fd = (g.variational_expectations(&y, &mp, &v).unwrap().value
                - g.variational_expectations(&y, &mm, &v).unwrap().value)
                / (2.0 * h);
            assert!((fd - ve.d_mean[i]).abs() < 1e-7);
            let mut vp = v;
            vp[i] += h;
            let mut vm = v;
            vm[i] -= h;
            let fd = (g.variational_expectations(&y, &m, &vp).unwrap().value
                - g.variational_expectations(&y, &m, &vm).unwrap().value)
                / (2.0 * h);
            assert!((fd - ve.d_var[i]).abs() < 1e-7);
        }
        let th = g.params()[0];
        g.set_params(&[th + h]).unwrap();
        let fp = g.variational_expectations(&y, &m, &v).unwrap().value;
        g.set_params(&[th - h]).unwrap();
        let fm = g.variational_expectations(&y, &m, &v).unwrap().value;
        g.set_params(&[th]).unwrap();
        assert!(((fp - fm) / (2.0 * h) - ve.d_params[0]).abs() < 1e-6);
        let py = g
            .predict_mean_var(Prediction {
                mean: m.to_vec(),
                var: v.to_vec(),
            })
            .unwrap();
        assert_eq!(py.mean, m.to_vec());
        assert!((py.var[0] - 0.5).abs() < 1e-14);
        // mismatched lengths are errors, not truncations or panics
        assert!(matches!(
            g.variational_expectations(&y, &m[..2], &v),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            g.log_prob(&m[..1], &y),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            g.predict_mean_var(Prediction {
                mean: m.to_vec(),
                var: vec![0.1]
            }),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            g.set_params(&[f64::NAN]),
            Err(GpError::NonFinite { .. })
        ));
        assert!(matches!(
            g.set_params(&[0.1, 0.2]),
            Err(GpError::ShapeMismatch { .. })
        ));
        g.set_trainable(false);
        assert_eq!(g.n_params(), 0);
        assert!(g
            .variational_expectations(&y, &m, &v)
            .unwrap()
            .d_params
            .is_empty());
        let spec: LikelihoodSpec =
            serde_json::from_str(r#"{"type":"Gaussian","variance":0.3}"#).unwrap();
        assert_eq!(spec.build().unwrap().n_params(), 1);
        assert!(Gaussian::new(0.0).is_err());
        assert!(Gaussian::new(f64::NAN).is_err());
    }
}
