//! Exact GP regression with a Gaussian likelihood (Rasmussen & Williams 2006, ch. 2 and 5;
//! GPflow `GPR`, GPyTorch `ExactGP` + `ExactMarginalLogLikelihood`, scikit-learn
//! `GaussianProcessRegressor`).
//!
//! - [`ExactGp`]: kernel + mean + [`Gaussian`] noise on training data `X [N, D]`, `y [N]`.
//! - objective ([`ExactGp::objective`]): the negative log marginal likelihood in nats summed over
//!   the data, with its analytic gradient `∂/∂K = ½ (K⁻¹ − α αᵀ)` reusing one Cholesky factor.
//! - parts: an [`ExactGpSpec`] (kernel, mean, likelihood with their values; checked by
//!   [`ExactGpSpec::validate`]) or the parts themselves ([`ExactGp::new`]).
//! - fit ([`ExactGp::fit`] with an [`ExactGpConfig`], checked by [`ExactGpConfig::validate`]):
//!   L-BFGS or Adam, optional seeded restarts, returning the crate's [`FitReport`](crate::FitReport).
//! - posterior: [`crate::GpModel`] (`predict_f`, `predict_y`, `predict_f_full_cov`, `sample_f`,
//!   `log_predictive_density`), cached Cholesky of the training covariance.
//! - persistence: [`crate::GpModel::to_json`] / [`crate::GpModel::from_json`],
//!   [`crate::GpModel::save`] / [`crate::GpModel::load`] (JSON: the spec, the unconstrained
//!   parameters and the training data).
//!
//! ```
//! use faer::Mat;
//! use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec};
//! use gprl_gp::GpModel;
//!
//! # fn main() -> gprl_gp::Result<()> {
//! let x = Mat::from_fn(20, 1, |i, _| i as f64 * 0.3);
//! let y: Vec<f64> = (0..20).map(|i| (i as f64 * 0.3).sin()).collect();
//! let mut gp = ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(1, 0.1))?;
//! let report = gp.fit(&ExactGpConfig::default())?;
//! assert!(report.objective < report.initial_objective);
//! let xs = Mat::from_fn(3, 1, |i, _| 0.5 + i as f64);
//! let p = gp.predict_f(xs.as_ref())?;
//! assert!((p.mean[0] - 0.5f64.sin()).abs() < 0.05 && p.var[0] > 0.0);
//! // a reloaded model is the same model, bit for bit
//! let back = ExactGp::from_json(&gp.to_json()?)?;
//! assert_eq!(back.params(), gp.params());
//! assert_eq!(back.predict_f(xs.as_ref())?, p);
//! // inputs of the wrong width are a typed error
//! let bad = Mat::<f64>::zeros(2, 3);
//! assert!(matches!(gp.predict_f(bad.as_ref()), Err(gprl_gp::GpError::ShapeMismatch { .. })));
//! # Ok(())
//! # }
//! ```

mod fit;
mod objective;
mod posterior;

use std::collections::BTreeMap;
use std::sync::OnceLock;

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

pub use crate::optim::OptimizerKind;
pub use fit::ExactGpConfig;

use crate::error::{check_dim, check_finite, GpError, Result};
use crate::kernels::{Kernel, KernelSpec};
use crate::likelihood::{Gaussian, Likelihood, LikelihoodSpec};
use crate::linalg::Cholesky;
use crate::mean::{MeanFunction, MeanSpec};

/// Serialisable description of an exact GP's parts (hyperparameters included, data excluded).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExactGpSpec {
    /// Covariance function.
    pub kernel: KernelSpec,
    /// Mean function (default zero).
    #[serde(default)]
    pub mean: MeanSpec,
    /// Must be `Gaussian`.
    pub likelihood: LikelihoodSpec,
}

impl ExactGpSpec {
    /// Checks that the parts build (positive, finite values; a Gaussian likelihood whose
    /// variance is above its lower bound); `InvalidConfig` / `NonFinite` name the first bad one.
    /// The input dimension is checked against the data by [`ExactGp::from_spec`].
    pub fn validate(&self) -> Result<()> {
        self.kernel.build()?;
        self.mean.build()?;
        self.build_likelihood()?;
        Ok(())
    }

    fn build_likelihood(&self) -> Result<Gaussian> {
        let LikelihoodSpec::Gaussian {
            variance,
            lower_bound,
            trainable,
        } = self.likelihood;
        let mut lik = Gaussian::with_lower_bound(variance, lower_bound)?;
        lik.set_trainable(trainable);
        Ok(lik)
    }

    /// Scaled squared exponential with ARD lengthscales (all `1`), kernel variance 1, zero mean,
    /// learned Gaussian noise with variance `noise`.
    pub fn scaled_se(input_dim: usize, noise: f64) -> Self {
        Self {
            kernel: KernelSpec::scaled_se(input_dim, 1.0, 1.0),
            mean: MeanSpec::Zero,
            likelihood: LikelihoodSpec::Gaussian {
                variance: noise,
                lower_bound: Gaussian::DEFAULT_LOWER_BOUND,
                trainable: true,
            },
        }
    }

    /// A data-adaptive default (the CLI's): scaled SE ARD with lengthscale `d` = the standard
    /// deviation of column `d` (1 if it is 0), kernel variance = `var(y)`, noise = `0.1 var(y)`,
    /// constant mean initialised at `mean(y)`. (`var(y)` falls back to 1 when it is 0.)
    pub fn default_for_data(x: MatRef<'_, f64>, y: &[f64]) -> Self {
        let n = x.nrows().max(1) as f64;
        let ls: Vec<f64> = (0..x.ncols())
            .map(|d| {
                let m = (0..x.nrows()).map(|i| x[(i, d)]).sum::<f64>() / n;
                let v = (0..x.nrows()).map(|i| (x[(i, d)] - m).powi(2)).sum::<f64>() / n;
                if v.is_finite() && v > 0.0 {
                    v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let my = y.iter().sum::<f64>() / y.len().max(1) as f64;
        let mut vy = y.iter().map(|v| (v - my).powi(2)).sum::<f64>() / y.len().max(1) as f64;
        if !(vy.is_finite() && vy > 0.0) {
            vy = 1.0;
        }
        Self {
            kernel: KernelSpec::Scale {
                variance: vy,
                inner: Box::new(KernelSpec::SquaredExponential {
                    lengthscales: ls,
                    variance: None,
                }),
            },
            mean: MeanSpec::Constant {
                value: if my.is_finite() { my } else { 0.0 },
            },
            likelihood: LikelihoodSpec::Gaussian {
                variance: 0.1 * vy,
                lower_bound: Gaussian::DEFAULT_LOWER_BOUND,
                trainable: true,
            },
        }
    }
}

/// The JSON of an exact GP ([`crate::GpModel::to_json`]): parts, hyperparameters and the
/// training data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SavedExactGp {
    /// Always `"exact"` (the tag [`crate::io::model_from_json`] dispatches on; the SVGP and
    /// deep GP files carry `"svgp"` / `"dgp"`).
    model: String,
    /// Model parts with fitted hyperparameters (natural units).
    spec: ExactGpSpec,
    /// The unconstrained parameters ([`crate::GpModel::params`]), which override the natural
    /// values of `spec` when present, so a reloaded model is bitwise the saved one (absent in
    /// files written before they were saved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    params: Option<Vec<f64>>,
    /// The unconstrained noise parameter when the noise is fixed (and so not in `params`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_param: Option<f64>,
    /// Training inputs, one row per point.
    x: Vec<Vec<f64>>,
    /// Training targets.
    y: Vec<f64>,
    /// Column names written by [`crate::io::save_model`] (ignored here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    metadata: Option<serde_json::Value>,
}

const MODEL_TAG: &str = "exact";

/// Cholesky of `K_XX + σ²_n I` and `α = (K + σ²I)⁻¹ (y − m(X))`.
#[derive(Debug, Clone)]
pub(crate) struct Posterior {
    pub(crate) chol: Cholesky,
    pub(crate) alpha: Vec<f64>,
}

/// Exact GP regression model; see the module docs.
#[derive(Debug)]
pub struct ExactGp {
    kernel: Box<dyn Kernel>,
    mean: Box<dyn MeanFunction>,
    likelihood: Gaussian,
    x: Mat<f64>,
    y: Vec<f64>,
    cache: OnceLock<std::result::Result<Posterior, GpError>>,
}

impl Clone for ExactGp {
    fn clone(&self) -> Self {
        Self {
            kernel: self.kernel.boxed_clone(),
            mean: self.mean.boxed_clone(),
            likelihood: self.likelihood,
            x: self.x.clone(),
            y: self.y.clone(),
            cache: self.cache.clone(),
        }
    }
}

/// Checks `x: [N, D]` has `d` columns (when given) and finite entries.
pub(crate) fn check_inputs(op: &'static str, x: MatRef<'_, f64>, d: Option<usize>) -> Result<()> {
    if let Some(d) = d {
        check_dim(op, "input columns D", d, x.ncols())?;
    }
    for j in 0..x.ncols() {
        for i in 0..x.nrows() {
            if !x[(i, j)].is_finite() {
                return Err(GpError::NonFinite {
                    what: format!("{op}: input row {i}, column {j}"),
                });
            }
        }
    }
    Ok(())
}

impl ExactGp {
    /// New model on training data `x: [N, D]`, `y: [N]`. Errors: empty data, `y.len() != N`,
    /// non-finite entries, kernel / mean input dimension different from D.
    pub fn new(
        x: MatRef<'_, f64>,
        y: &[f64],
        kernel: Box<dyn Kernel>,
        mean: Box<dyn MeanFunction>,
        likelihood: Gaussian,
    ) -> Result<Self> {
        if x.nrows() == 0 || x.ncols() == 0 {
            return Err(GpError::InvalidConfig {
                what: format!(
                    "exact GP needs non-empty training inputs, got [{}, {}]",
                    x.nrows(),
                    x.ncols()
                ),
            });
        }
        check_dim("ExactGp::new", "len(y) vs rows of X", x.nrows(), y.len())?;
        // N × N Gram matrix, its factor and the gradient scratch, before allocating any.
        let (n, d) = (x.nrows() as f64, x.ncols() as f64);
        crate::error::check_size(
            || format!("an exact GP on {} rows of {} inputs", x.nrows(), x.ncols()),
            4.0 * n * n + 2.0 * n * d,
        )?;
        check_inputs("ExactGp::new", x, None)?;
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(GpError::NonFinite {
                what: format!("ExactGp::new: target y[{i}]"),
            });
        }
        if let Some(d) = kernel.input_dim() {
            check_dim("ExactGp::new (kernel)", "input columns D", d, x.ncols())?;
        }
        if let Some(d) = mean.input_dim() {
            check_dim("ExactGp::new (mean)", "input columns D", d, x.ncols())?;
        }
        Ok(Self {
            kernel,
            mean,
            likelihood,
            x: x.to_owned(),
            y: y.to_vec(),
            cache: OnceLock::new(),
        })
    }

    /// New model from a spec (see [`ExactGpSpec::scaled_se`], [`ExactGpSpec::default_for_data`]).
    pub fn from_spec(x: MatRef<'_, f64>, y: &[f64], spec: &ExactGpSpec) -> Result<Self> {
        let lik = spec.build_likelihood()?;
        Self::new(x, y, spec.kernel.build()?, spec.mean.build()?, lik)
    }

    /// The spec with the current hyperparameters.
    pub fn spec(&self) -> ExactGpSpec {
        ExactGpSpec {
            kernel: self.kernel.spec(),
            mean: self.mean.spec(),
            likelihood: self.likelihood.spec(),
        }
    }

    /// Training inputs `[N, D]`.
    pub fn x(&self) -> MatRef<'_, f64> {
        self.x.as_ref()
    }
    /// Training targets.
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    /// Number of training points N.
    pub fn n_data(&self) -> usize {
        self.y.len()
    }
    /// The kernel.
    pub fn kernel(&self) -> &dyn Kernel {
        self.kernel.as_ref()
    }
    /// The mean function.
    pub fn mean(&self) -> &dyn MeanFunction {
        self.mean.as_ref()
    }
    /// The Gaussian likelihood.
    pub fn likelihood(&self) -> &Gaussian {
        &self.likelihood
    }
    /// Fixes (`false`) or frees (`true`) the noise variance (changes `n_params`).
    pub fn set_noise_trainable(&mut self, trainable: bool) {
        self.likelihood.set_trainable(trainable);
    }
    /// Sets the noise variance σ²_n.
    pub fn set_noise_variance(&mut self, variance: f64) -> Result<()> {
        self.likelihood.set_variance(variance)?;
        self.cache = OnceLock::new();
        Ok(())
    }

    fn params_vec(&self) -> Vec<f64> {
        let mut p = self.kernel.params();
        p.extend(self.mean.params());
        p.extend(self.likelihood.params());
        p
    }

    /// Sets the flat parameters after checking their number and finiteness (so that no part is
    /// changed when one would refuse its values).
    fn set_params_checked(&mut self, op: &'static str, p: &[f64]) -> Result<()> {
        check_dim(op, "number of parameters", self.params_vec().len(), p.len())?;
        check_finite(op, p.iter().copied())?;
        let nk = self.kernel.n_params();
        let nm = self.mean.n_params();
        self.cache = OnceLock::new();
        self.kernel.set_params(&p[..nk])?;
        self.mean.set_params(&p[nk..nk + nm])?;
        self.likelihood.set_params(&p[nk + nm..])
    }

    /// The cached posterior factorisation (computed on first use after a parameter change).
    pub(crate) fn posterior(&self) -> Result<&Posterior> {
        self.cache
            .get_or_init(|| self.compute_posterior())
            .as_ref()
            .map_err(|e| e.clone())
    }

    fn compute_posterior(&self) -> Result<Posterior> {
        let k = self.train_cov()?;
        let chol = Cholesky::factor(k.as_ref())?;
        let r = self.residual()?;
        let alpha = chol.solve_vec(&r);
        Ok(Posterior { chol, alpha })
    }

    /// `K_XX + σ²_n I`.
    pub(crate) fn train_cov(&self) -> Result<Mat<f64>> {
        let mut k = self.kernel.k(self.x.as_ref(), self.x.as_ref())?;
        let s2 = self.likelihood.variance();
        for i in 0..k.nrows() {
            k[(i, i)] += s2;
        }
        Ok(k)
    }

    /// `y − m(X)`.
    pub(crate) fn residual(&self) -> Result<Vec<f64>> {
        let m = self.mean.eval(self.x.as_ref())?;
        Ok(self.y.iter().zip(m).map(|(y, m)| y - m).collect())
    }

    /// Hyperparameters in natural units (see [`crate::GpModel::hyperparameters`]).
    pub(crate) fn hyperparameter_map(&self) -> BTreeMap<String, f64> {
        let mut out: BTreeMap<String, f64> = self
            .kernel
            .param_names()
            .into_iter()
            .zip(self.kernel.natural_params())
            .map(|(n, v)| (format!("kernel.{n}"), v))
            .collect();
        out.extend(
            self.mean
                .param_names()
                .into_iter()
                .zip(self.mean.params())
                .map(|(n, v)| (format!("mean.{n}"), v)),
        );
        out.insert("likelihood.variance".into(), self.likelihood.variance());
        out
    }

    /// The JSON form (spec with hyperparameters, parameters, training data).
    fn to_saved(&self) -> SavedExactGp {
        SavedExactGp {
            model: MODEL_TAG.into(),
            spec: self.spec(),
            params: Some(self.params_vec()),
            noise_param: (!self.likelihood.trainable()).then(|| self.likelihood.raw_param()),
            x: (0..self.x.nrows())
                .map(|i| (0..self.x.ncols()).map(|j| self.x[(i, j)]).collect())
                .collect(),
            y: self.y.clone(),
            metadata: None,
        }
    }

    /// Rebuilds a model from its JSON form (validating everything [`ExactGp::new`] does).
    fn from_saved(s: &SavedExactGp) -> Result<Self> {
        if s.model != MODEL_TAG {
            return Err(GpError::Serde(format!(
                "expected \"model\": {MODEL_TAG:?}, got {:?}",
                s.model
            )));
        }
        let d = s.x.first().map_or(0, |r| r.len());
        if let Some(i) = s.x.iter().position(|r| r.len() != d) {
            return Err(GpError::ShapeMismatch {
                op: "ExactGp::load",
                expected: format!("rows of length {d}"),
                got: format!("row {i} of length {}", s.x[i].len()),
            });
        }
        let x = Mat::from_fn(s.x.len(), d, |i, j| s.x[i][j]);
        let mut gp = Self::from_spec(x.as_ref(), &s.y, &s.spec)?;
        if let Some(p) = &s.params {
            gp.set_params_checked("ExactGp::from_json (params)", p)
                .map_err(|e| GpError::Serde(format!("params: {e}")))?;
        }
        if let Some(t) = s.noise_param {
            gp.likelihood.set_raw_param(t)?;
        }
        Ok(gp)
    }

    pub(crate) fn to_json_impl(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_saved())?)
    }

    pub(crate) fn from_json_impl(s: &str) -> Result<Self> {
        let saved: SavedExactGp = serde_json::from_str(s)?;
        Self::from_saved(&saved)
    }
}
