//! Sparse variational Gaussian process regression (SVGP; Hensman, Matthews & Ghahramani 2015,
//! "Scalable Variational Gaussian Process Classification"), as GPflow's `SVGP(whiten=True)` and
//! GPyTorch's `ApproximateGP` + `VariationalStrategy` + `CholeskyVariationalDistribution`.
//!
//! - `M` inducing inputs `Z` (learned; initialised from the data by k-means, see
//!   [`InducingInit`]), whitened `q(v) = N(m, S Sᵀ)` with `S` lower triangular and a free-sign
//!   diagonal (GPyTorch / GPflow), a prior mean ([`MeanFunction`]), any [`Kernel`], and the
//!   [`Gaussian`] likelihood with learned noise `σ² = 1e-6 + softplus(θ)`.
//! - Objective: the minibatch ELBO `(N/B) Σ_b E_q[log N(y_b | f_b, σ²)] − KL(q(v) ‖ p(v))`
//!   ([`Svgp::elbo`], with analytic gradients from the fused reverse pass of [`SvgpUnit`] in `unit.rs`).
//!   GPyTorch's `VariationalELBO` returns this divided by N.
//! - Training: Adam with persistent state ([`Svgp::step`] for one minibatch step, e.g. the
//!   warm-started refits of GP-Q; [`Svgp::fit`] for a whole run).
//! - Prediction and joint draws through [`GpModel`](crate::GpModel); the optimal Gaussian `q(u)` in closed form
//!   (Titsias 2009) by [`Svgp::set_optimal_variational`]; JSON save / load.
//!
//! ```
//! use gprl_gp::svgp::{Svgp, SvgpConfig};
//! use gprl_gp::GpModel;
//! let x = faer::Mat::from_fn(40, 1, |i, _| i as f64 / 40.0);
//! let y: Vec<f64> = (0..40).map(|i| (6.0 * i as f64 / 40.0).sin()).collect();
//! // a checked config: Svgp::new validates it (SvgpConfig::validate) before using it
//! let cfg = SvgpConfig { num_inducing: 10, iters: 200, lr: 0.05, ..SvgpConfig::default() };
//! let mut gp = Svgp::new(&cfg, x.as_ref(), &y)?;
//! let report = gp.fit(x.as_ref(), &y)?; // the negative ELBO went down
//! assert!(report.objective < report.initial_objective);
//! let p = gp.predict_f(x.as_ref())?;
//! assert!((p.mean[20] - y[20]).abs() < 0.2 && p.var[20] > 0.0);
//! // save / load: the same model, bit for bit
//! let back = Svgp::from_json(&gp.to_json()?)?;
//! assert_eq!(back.params(), gp.params());
//! assert_eq!(back.predict_f(x.as_ref())?, p);
//! // setters are checked
//! assert!(gp.set_lr(f64::NAN).is_err());
//! # Ok::<(), gprl_gp::GpError>(())
//! ```
//!
//! Layout, one file per verb (as [`crate::exact`]): [`SvgpConfig`] in `config.rs`; the ELBO and
//! its gradient in `objective.rs`; Adam ([`Svgp::step`], [`Svgp::fit`]) in `fit.rs`; the
//! closed-form `q(u)` in `optimal.rs`; the `Kzz` factor for repeated predictions
//! ([`SvgpFactor`]) in `factor.rs`; prediction and the [`GpModel`](crate::GpModel)
//! implementation in `predict.rs`; JSON in `io.rs`. The building blocks, shared with the deep
//! GP: one variational unit ([`SvgpUnit`]) and its fused reverse pass (`unit.rs`), its fast SE
//! kernel (`sekernel.rs`) and the inducing-point initialisation ([`init`]); the optimiser is the
//! crate's one Adam ([`crate::optim::Adam`]). This file holds what the model is: its parts,
//! construction and accessors.

pub mod init;
pub(crate) mod sekernel;
pub(crate) mod unit;

mod config;
mod factor;
mod fit;
pub(crate) mod io;
mod objective;
mod optimal;
mod predict;

use std::collections::BTreeMap;

use faer::{Mat, MatRef};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use config::{MeanKind, SvgpConfig};
pub use factor::SvgpFactor;
pub use init::{init_inducing, InducingInit};
pub(crate) use unit::UnitCache;
pub use unit::{SvgpUnit, UnitGrad};

use crate::error::{check_dim, check_finite, GpError, Result};
use crate::kernels::{Kernel, KernelSpec};
use crate::likelihood::Gaussian;
use crate::mean::{MeanFunction, MeanSpec};

/// Gradients of the ELBO for an [`Svgp`] (same layout as the model).
#[derive(Debug, Clone)]
pub struct SvgpGrad {
    /// The unit's gradient.
    pub unit: UnitGrad,
    /// `∂ELBO/∂θ_likelihood` (unconstrained; empty when the noise is fixed).
    pub likelihood: Vec<f64>,
}

/// A sparse variational GP regression model; see the module docs.
#[derive(Debug, Clone)]
pub struct Svgp {
    unit: SvgpUnit,
    likelihood: Gaussian,
    learn_inducing: bool,
    config: SvgpConfig,
    adam: Option<crate::optim::Adam>,
    cache: UnitCache,
    grad: Option<SvgpGrad>,
    rng: ChaCha8Rng,
    /// Bumped at every parameter change (so stale [`SvgpFactor`]s are refused).
    version: u64,
}

impl Svgp {
    /// A model initialised from training data: `Z` from `x` by `config.inducing_init`, `m = 0`,
    /// `S = I` (GPyTorch's initialisation), the constant mean at the target mean, the kernel of
    /// `config.kernel` (default scaled SE-ARD, all ones) and σ² = `config.init_noise`.
    pub fn new(config: &SvgpConfig, x: MatRef<'_, f64>, y: &[f64]) -> Result<Self> {
        config.validate()?;
        check_dim("Svgp::new", "len(y) vs rows of x", x.nrows(), y.len())?;
        config.check_size(x.nrows(), x.ncols())?;
        if x.nrows() == 0 || x.ncols() == 0 {
            return Err(GpError::InvalidConfig {
                what: "training data is empty".into(),
            });
        }
        check_finite(
            "training inputs",
            (0..x.ncols()).flat_map(|d| (0..x.nrows()).map(move |i| x[(i, d)])),
        )?;
        check_finite("training targets", y.iter().copied())?;
        let d = x.ncols();
        let kernel = match &config.kernel {
            Some(spec) => spec.build_for_dim(d)?,
            None => KernelSpec::scaled_se(d, 1.0, 1.0).build()?,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let z = init_inducing(x, config.num_inducing, config.inducing_init, &mut rng);
        let ybar = y.iter().sum::<f64>() / y.len() as f64;
        let mean = match config.mean {
            MeanKind::Zero => MeanSpec::Zero,
            MeanKind::Constant => MeanSpec::Constant { value: ybar },
            MeanKind::Linear => MeanSpec::Linear {
                weights: vec![0.0; d],
                bias: ybar,
            },
        }
        .build()?;
        Self::from_parts(config, kernel, z, mean, config.init_noise)
    }

    /// A model from explicit parts: `q(v) = N(0, I)`; `z: [M, D]` (M is taken from `z`, not
    /// from the config, which is checked by [`SvgpConfig::validate`]).
    pub fn from_parts(
        config: &SvgpConfig,
        kernel: Box<dyn Kernel>,
        z: Mat<f64>,
        mean: Box<dyn MeanFunction>,
        noise: f64,
    ) -> Result<Self> {
        config.validate()?;
        let mut likelihood = Gaussian::new(noise)?;
        likelihood.set_trainable(config.learn_noise);
        let unit = SvgpUnit::new(kernel, z, mean, config.jitter)?;
        Ok(Svgp {
            unit,
            likelihood,
            learn_inducing: config.learn_inducing,
            config: config.clone(),
            adam: None,
            cache: UnitCache::default(),
            grad: None,
            rng: ChaCha8Rng::seed_from_u64(config.seed.wrapping_add(0x5eed)),
            version: 0,
        })
    }

    /// The variational unit (kernel, Z, q(v), mean), read-only.
    pub fn unit(&self) -> &SvgpUnit {
        &self.unit
    }

    /// The configuration.
    pub fn config(&self) -> &SvgpConfig {
        &self.config
    }

    /// Likelihood noise variance σ².
    pub fn noise(&self) -> f64 {
        self.likelihood.variance()
    }

    /// The Gaussian likelihood.
    pub fn likelihood(&self) -> &Gaussian {
        &self.likelihood
    }

    /// Sets σ² (> 1e-6, the likelihood's lower bound; `InvalidConfig` otherwise, the model
    /// unchanged).
    pub fn set_noise(&mut self, noise: f64) -> Result<()> {
        self.likelihood.set_variance(noise)?;
        self.version += 1;
        Ok(())
    }

    /// Fixes or frees σ² in training (changes the parameter count: resets Adam).
    pub fn set_learn_noise(&mut self, learn: bool) {
        if learn != self.likelihood.trainable() {
            self.adam = None;
        }
        self.likelihood.set_trainable(learn);
        self.config.learn_noise = learn;
    }

    /// Sets the whitened variational parameters `m [M]` and lower-triangular `S [M, M]`
    /// (`ShapeMismatch` / `NonFinite` otherwise, the model unchanged).
    pub fn set_variational(&mut self, q_mu: &[f64], q_sqrt: MatRef<'_, f64>) -> Result<()> {
        self.unit.set_variational(q_mu, q_sqrt)?;
        self.version += 1;
        Ok(())
    }

    /// Hyperparameters in natural units (see [`GpModel::hyperparameters`](crate::GpModel)).
    pub(crate) fn hyperparameter_map(&self) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        self.unit.hyperparameters_into("", &mut out);
        out.insert("likelihood.variance".into(), self.noise());
        out
    }

    /// Number of inducing points.
    pub fn num_inducing(&self) -> usize {
        self.unit.num_inducing()
    }

    /// `KL(q(v) ‖ p(v))`.
    pub fn kl(&self) -> f64 {
        self.unit.kl()
    }

    fn check_xy(&self, op: &'static str, x: MatRef<'_, f64>, y: &[f64]) -> Result<()> {
        check_dim(op, "columns of x", self.unit.input_dim(), x.ncols())?;
        check_dim(op, "len(y) vs rows of x", x.nrows(), y.len())?;
        if x.nrows() == 0 {
            return Err(GpError::InvalidConfig {
                what: format!("{op}: empty batch"),
            });
        }
        Ok(())
    }
}
