//! Sparse variational Gaussian process regression (SVGP; Hensman, Matthews & Ghahramani 2015,
//! "Scalable Variational Gaussian Process Classification"), as GPflow's `SVGP(whiten=True)` and
//! GPyTorch's `ApproximateGP` + `VariationalStrategy` + `CholeskyVariationalDistribution`.
//!
//! - `M` inducing inputs `Z` (learned; initialised from the data by k-means, see
//!   [`InducingInit`]), whitened `q(v) = N(m, S Sᵀ)` with `S` lower triangular and a free-sign
//!   diagonal (GPyTorch / GPflow), a prior mean ([`MeanFunction`]), any [`Kernel`], and the
//!   [`Gaussian`] likelihood with learned noise `σ² = 1e-6 + softplus(θ)`.
//! - Objective: the minibatch ELBO `(N/B) Σ_b E_q[log N(y_b | f_b, σ²)] − KL(q(v) ‖ p(v))`
//!   ([`Svgp::elbo`], with analytic gradients from the fused reverse pass in [`unit`]).
//!   GPyTorch's `VariationalELBO` returns this divided by N.
//! - Training: Adam with persistent state ([`Svgp::step`] for one minibatch step, e.g. the
//!   warm-started refits of GP-Q; [`Svgp::fit`] for a whole run).
//! - Prediction and joint draws through [`GpModel`]; the optimal Gaussian `q(u)` in closed form
//!   (Titsias 2009) by [`Svgp::set_optimal_variational`]; JSON save / load.
//!
//! ```
//! use gprl_gp::svgp::{Svgp, SvgpConfig};
//! use gprl_gp::GpModel;
//! let x = faer::Mat::from_fn(40, 1, |i, _| i as f64 / 40.0);
//! let y: Vec<f64> = (0..40).map(|i| (6.0 * i as f64 / 40.0).sin()).collect();
//! let cfg = SvgpConfig { num_inducing: 10, iters: 200, lr: 0.05, ..SvgpConfig::default() };
//! let mut gp = Svgp::new(&cfg, x.as_ref(), &y)?;
//! let report = gp.fit(x.as_ref(), &y)?;
//! assert!(report.final_elbo > report.initial_elbo);
//! let (mean, var) = gp.predict_f(x.as_ref())?;
//! assert!((mean[20] - y[20]).abs() < 0.2 && var[20] > 0.0);
//! # Ok::<(), gprl_gp::GpError>(())
//! ```

pub mod adam;
pub mod init;
pub mod sekernel;
pub mod unit;

use faer::{Mat, MatRef};
use rand::rngs::StdRng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

pub use adam::{AdamParams, AdamState};
pub use init::{init_inducing, InducingInit};
pub use unit::{SvgpUnit, UnitCache, UnitGrad};

use crate::error::{check_dim, GpError, Result};
use crate::kernels::{Kernel, KernelSpec};
use crate::likelihood::{Gaussian, Likelihood};
use crate::mean::{MeanFunction, MeanSpec};
use crate::model::GpModel;

/// Which prior mean a model starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MeanKind {
    /// Zero mean.
    Zero,
    /// A learned constant, initialised to the mean of the targets (GPyTorch `ConstantMean`).
    #[default]
    Constant,
    /// A learned linear function, initialised to zero weights and the target mean.
    Linear,
}

/// Configuration of an [`Svgp`] (serde; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SvgpConfig {
    /// Number of inducing points M (default 128).
    pub num_inducing: usize,
    /// Adam steps taken by [`Svgp::fit`] (default 1000).
    pub iters: usize,
    /// Minibatch size B; 0 means full batch (default 0).
    pub batch_size: usize,
    /// Adam learning rate (default 0.01).
    pub lr: f64,
    /// Seed of the inducing-point initialisation and of the minibatch order (default 0).
    pub seed: u64,
    /// Absolute jitter added to `Kzz` and to the prior variance (default 1e-6, GPyTorch's f64
    /// `variational_cholesky_jitter`).
    pub jitter: f64,
    /// Initial likelihood noise variance σ² (default 0.1).
    pub init_noise: f64,
    /// Whether σ² is learned (default true).
    pub learn_noise: bool,
    /// Whether the inducing inputs are learned (default true).
    pub learn_inducing: bool,
    /// Prior mean (default constant).
    pub mean: MeanKind,
    /// Inducing-point initialisation (default k-means).
    pub inducing_init: InducingInit,
    /// Kernel; `None` is `Scale(SquaredExponential)` with ARD lengthscales 1 and variance 1.
    pub kernel: Option<KernelSpec>,
}

impl Default for SvgpConfig {
    fn default() -> Self {
        SvgpConfig {
            num_inducing: 128,
            iters: 1000,
            batch_size: 0,
            lr: 0.01,
            seed: 0,
            jitter: 1e-6,
            init_noise: 0.1,
            learn_noise: true,
            learn_inducing: true,
            mean: MeanKind::Constant,
            inducing_init: InducingInit::Kmeans,
            kernel: None,
        }
    }
}

impl SvgpConfig {
    /// Checks the values; [`GpError::InvalidConfig`] names the first bad field.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(GpError::InvalidConfig { what });
        if self.num_inducing == 0 {
            return bad("num_inducing must be at least 1".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("lr must be positive and finite, got {}", self.lr));
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return bad(format!(
                "jitter must be finite and >= 0, got {}",
                self.jitter
            ));
        }
        if !(self.init_noise.is_finite() && self.init_noise > 0.0) {
            return bad(format!(
                "init_noise must be positive and finite, got {}",
                self.init_noise
            ));
        }
        if let Some(k) = &self.kernel {
            k.build()?;
        }
        Ok(())
    }
}

/// Summary of a [`Svgp::fit`] run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Adam steps taken.
    pub iters: usize,
    /// Full-data ELBO (nats, summed over the data) before training.
    pub initial_elbo: f64,
    /// Full-data ELBO after training.
    pub final_elbo: f64,
    /// Minibatch ELBO estimate (scaled to N) at every step.
    pub trace: Vec<f64>,
}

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
    adam: Option<AdamState>,
    cache: UnitCache,
    grad: Option<SvgpGrad>,
    rng: StdRng,
}

impl Svgp {
    /// A model initialised from training data: `Z` from `x` by `config.inducing_init`, `m = 0`,
    /// `S = I` (GPyTorch's initialisation), the constant mean at the target mean, the kernel of
    /// `config.kernel` (default scaled SE-ARD, all ones) and σ² = `config.init_noise`.
    pub fn new(config: &SvgpConfig, x: MatRef<'_, f64>, y: &[f64]) -> Result<Self> {
        config.validate()?;
        check_dim("Svgp::new", "len(y) vs rows of x", x.nrows(), y.len())?;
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
        let mut rng = StdRng::seed_from_u64(config.seed);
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
    /// from the config).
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
        let m = z.nrows();
        let unit = SvgpUnit {
            kernel,
            z,
            q_mu: vec![0.0; m],
            q_sqrt: Mat::identity(m, m),
            mean,
            jitter: config.jitter,
        };
        unit.validate()?;
        Ok(Svgp {
            unit,
            likelihood,
            learn_inducing: config.learn_inducing,
            config: config.clone(),
            adam: None,
            cache: UnitCache::default(),
            grad: None,
            rng: StdRng::seed_from_u64(config.seed.wrapping_add(0x5eed)),
        })
    }

    /// The variational unit (kernel, Z, q(v), mean).
    pub fn unit(&self) -> &SvgpUnit {
        &self.unit
    }

    /// Mutable access to the unit (resets the Adam state, since parameters may change shape).
    pub fn unit_mut(&mut self) -> &mut SvgpUnit {
        self.adam = None;
        self.grad = None;
        &mut self.unit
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

    /// Sets σ² (> 1e-6, the likelihood's lower bound).
    pub fn set_noise(&mut self, noise: f64) -> Result<()> {
        self.likelihood.set_variance(noise)
    }

    /// Fixes or frees σ² in training (changes the parameter count: resets Adam).
    pub fn set_learn_noise(&mut self, learn: bool) {
        if learn != self.likelihood.trainable() {
            self.adam = None;
        }
        self.likelihood.set_trainable(learn);
        self.config.learn_noise = learn;
    }

    /// Sets the whitened variational parameters `m [M]` and lower-triangular `S [M, M]`.
    pub fn set_variational(&mut self, q_mu: &[f64], q_sqrt: MatRef<'_, f64>) -> Result<()> {
        let m = self.unit.num_inducing();
        check_dim("Svgp::set_variational", "len(q_mu)", m, q_mu.len())?;
        if q_sqrt.nrows() != m || q_sqrt.ncols() != m {
            return Err(GpError::ShapeMismatch {
                op: "Svgp::set_variational",
                expected: format!("q_sqrt [{m}, {m}]"),
                got: format!("[{}, {}]", q_sqrt.nrows(), q_sqrt.ncols()),
            });
        }
        self.unit.q_mu.copy_from_slice(q_mu);
        self.unit.q_sqrt = Mat::from_fn(m, m, |i, j| if i >= j { q_sqrt[(i, j)] } else { 0.0 });
        self.unit.validate()
    }

    /// Fitted hyperparameters in natural units (kernel, mean, `likelihood.variance`), as
    /// [`crate::exact::ExactGp::hyperparameters`] reports them; `Z` and `q(u)` are not included.
    pub fn hyperparameters(&self) -> Vec<(String, f64)> {
        let mut out = self.unit.hyperparameters("");
        out.push(("likelihood.variance".into(), self.noise()));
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

    /// The ELBO on a batch `(x, y)` taken from `n_total` points:
    /// `(n_total/B) Σ_b E_q[log p(y_b|f_b)] − KL` (nats). Without gradients.
    pub fn elbo(&mut self, x: MatRef<'_, f64>, y: &[f64], n_total: usize) -> Result<f64> {
        self.check_xy("Svgp::elbo", x, y)?;
        let mut cache = std::mem::take(&mut self.cache);
        let r = self.unit.forward(x, &mut cache);
        let out = r.map(|_| {
            let scale = n_total as f64 / x.nrows() as f64;
            let ve = self
                .likelihood
                .variational_expectations(y, &cache.mean, &cache.var);
            scale * ve.value - self.unit.kl()
        });
        self.cache = cache;
        out
    }

    /// The ELBO on a batch and its gradient wrt every parameter (in `self`'s gradient buffer,
    /// returned by reference). Parameters that are fixed (noise, inducing inputs when
    /// `learn_inducing` is false) still get their gradient computed here; [`Svgp::step`] skips them.
    pub fn elbo_and_grad(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, &SvgpGrad)> {
        let elbo = self.elbo_and_grad_impl(x, y, n_total, true)?;
        Ok((elbo, self.grad.as_ref().expect("set by elbo_and_grad_impl")))
    }

    /// The ELBO and its gradient into `self.grad`. With `with_kl_sqrt` false the KL term's
    /// gradient with respect to `S` is left out (and `grad.unit.q_sqrt` is overwritten rather
    /// than cleared and accumulated): [`Svgp::step`] adds it inside the Adam pass.
    fn elbo_and_grad_impl(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        with_kl_sqrt: bool,
    ) -> Result<f64> {
        self.check_xy("Svgp::elbo_and_grad", x, y)?;
        let b = x.nrows();
        let mut cache = std::mem::take(&mut self.cache);
        if let Err(e) = self.unit.forward(x, &mut cache) {
            self.cache = cache;
            return Err(e);
        }
        let scale = n_total as f64 / b as f64;
        let ve = self
            .likelihood
            .variational_expectations(y, &cache.mean, &cache.var);
        let dmu: Vec<f64> = ve.d_mean.iter().map(|g| scale * g).collect();
        let dvar: Vec<f64> = ve.d_var.iter().map(|g| scale * g).collect();
        let elbo = scale * ve.value - self.unit.kl();
        let mut grad = match self.grad.take() {
            Some(g)
                if g.unit.q_mu.len() == self.unit.num_inducing()
                    && g.unit.kernel.len() == self.unit.kernel.n_params() =>
            {
                g
            }
            _ => SvgpGrad {
                unit: UnitGrad::zeros_like(&self.unit),
                likelihood: Vec::new(),
            },
        };
        if with_kl_sqrt {
            grad.unit.clear();
            self.unit
                .backward(x, &mut cache, &dmu, &dvar, &mut grad.unit, None);
            self.unit.kl_backward(-1.0, &mut grad.unit);
        } else {
            let g = &mut grad.unit;
            g.kernel.fill(0.0);
            g.z.fill(0.0);
            g.q_mu.fill(0.0);
            g.mean.fill(0.0);
            self.unit
                .backward_impl(x, &mut cache, &dmu, &dvar, g, None, faer::Accum::Replace);
            // the KL's m-gradient (the S part is added in the Adam pass)
            for (gm, &v) in g.q_mu.iter_mut().zip(&self.unit.q_mu) {
                *gm += -v;
            }
        }
        grad.likelihood = ve.d_params.iter().map(|g| scale * g).collect();
        self.cache = cache;
        self.grad = Some(grad);
        Ok(elbo)
    }

    /// One Adam step on the negative ELBO of the minibatch `(x_batch, y_batch)` out of `n_total`
    /// points, with persistent optimiser state (warm start across calls). Returns the minibatch
    /// ELBO before the step.
    pub fn step(
        &mut self,
        x_batch: MatRef<'_, f64>,
        y_batch: &[f64],
        n_total: usize,
    ) -> Result<f64> {
        let elbo = self.elbo_and_grad_impl(x_batch, y_batch, n_total, false)?;
        if !elbo.is_finite() {
            return Err(GpError::NonFinite {
                what: "ELBO".into(),
            });
        }
        let n = self.n_params();
        let lr = self.config.lr;
        let adam = match self.adam.take() {
            Some(a) if a.len() == n => a,
            _ => AdamState::new(n, AdamParams::with_lr(lr)),
        };
        let mut adam = adam;
        adam.begin();
        let grad = self.grad.take().expect("computed above");
        let learn_inducing = self.learn_inducing;
        let mut block = 0usize;
        let nz = self.unit.input_dim();
        // blocks: kernel, the D columns of Z, m, the M columns of S, the prior mean
        let first_s = 2 + nz;
        let last_s = first_s + self.unit.num_inducing();
        self.unit.visit_params(&grad.unit, &mut |p, g| {
            let is_z = block >= 1 && block <= nz;
            if is_z && !learn_inducing {
                adam.skip_block(p.len());
            } else if block >= first_s && block < last_s {
                // S column (diagonal first), with the KL gradient −(S − diag(1/S_jj)) added
                adam.ascend_block_kl(p, g, -1.0);
            } else {
                adam.ascend_block(p, g);
            }
            block += 1;
        });
        let mut lp = self.likelihood.params();
        adam.ascend_block(&mut lp, &grad.likelihood);
        self.likelihood.set_params(&lp);
        self.grad = Some(grad);
        self.adam = Some(adam);
        Ok(elbo)
    }

    /// Adam's step count so far.
    pub fn adam_steps(&self) -> u64 {
        self.adam.as_ref().map_or(0, |a| a.steps())
    }

    /// Drops the Adam state (the next [`Svgp::step`] starts with fresh moments).
    pub fn reset_optimizer(&mut self) {
        self.adam = None;
    }

    /// Sets the Adam learning rate (keeps the moments).
    pub fn set_lr(&mut self, lr: f64) {
        self.config.lr = lr;
        if let Some(a) = self.adam.as_mut() {
            a.hp.lr = lr;
        }
    }

    /// `config.iters` Adam steps on `(x, y)`: full batch when `config.batch_size` is 0 or ≥ N,
    /// else minibatches of that size drawn by shuffled epochs (seeded).
    pub fn fit(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<FitReport> {
        self.check_xy("Svgp::fit", x, y)?;
        check_finite("training targets", y.iter().copied())?;
        let n = x.nrows();
        let initial_elbo = self.elbo(x, y, n)?;
        let mut batches = crate::optim::Minibatches::new(n, x.ncols(), self.config.batch_size);
        let mut trace = Vec::with_capacity(self.config.iters);
        for _ in 0..self.config.iters {
            let e = if batches.is_full() {
                self.step(x, y, n)?
            } else {
                let (xb, yb) = batches.next_batch(x, y, &mut self.rng);
                self.step(xb, yb, n)?
            };
            trace.push(e);
        }
        let final_elbo = self.elbo(x, y, n)?;
        Ok(FitReport {
            iters: self.config.iters,
            initial_elbo,
            final_elbo,
            trace,
        })
    }

    /// Sets `q(v)` to the optimal Gaussian for the Gaussian likelihood on the full data
    /// (Titsias 2009), in whitened form: with `A = L⁻¹ Kzx`,
    /// `Σ = (I + A Aᵀ/σ²)⁻¹`, `m = Σ A (y − μ₀(X)) / σ²`, `S = chol(Σ)`.
    /// With `Z = X` (and no jitter) the ELBO then equals the exact log marginal likelihood.
    pub fn set_optimal_variational(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<()> {
        self.check_xy("Svgp::set_optimal_variational", x, y)?;
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        let a = {
            let mut a = self.unit.kernel.k(self.unit.z.as_ref(), x);
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                cache.l.as_ref(),
                a.as_mut(),
                faer::Par::Seq,
            );
            a
        };
        let m = self.unit.num_inducing();
        let noise = self.noise();
        let mut prec = crate::linalg::mm_nt(a.as_ref(), a.as_ref());
        for j in 0..m {
            for i in 0..m {
                prec[(i, j)] /= noise;
            }
            prec[(j, j)] += 1.0;
        }
        let pc = crate::linalg::Cholesky::factor(prec.as_ref())?;
        let sigma = pc.inverse();
        let s = crate::linalg::Cholesky::factor(sigma.as_ref())?;
        let mu0 = self.unit.mean.eval(x);
        let r = Mat::from_fn(x.nrows(), 1, |i, _| (y[i] - mu0[i]) / noise);
        let ar = crate::linalg::mm(a.as_ref(), r.as_ref());
        let qm = crate::linalg::mm(sigma.as_ref(), ar.as_ref());
        let q_mu: Vec<f64> = (0..m).map(|i| qm[(i, 0)]).collect();
        self.set_variational(&q_mu, s.l())
    }

    /// The serialisable state.
    pub fn to_state(&self) -> SvgpState {
        SvgpState::from_unit(&self.unit, self.noise(), &self.config)
    }

    /// Rebuilds a model from its state.
    pub fn from_state(state: &SvgpState) -> Result<Self> {
        let unit = state.unit.to_unit()?;
        let mut cfg = state.config.clone();
        cfg.jitter = unit.jitter;
        let mut gp = Svgp::from_parts(
            &cfg,
            unit.kernel.clone(),
            unit.z.clone(),
            unit.mean.clone(),
            state.noise,
        )?;
        gp.unit = unit;
        Ok(gp)
    }

    /// JSON text of [`Svgp::to_state`].
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_state())?)
    }

    /// Model from JSON written by [`Svgp::to_json`].
    pub fn from_json(s: &str) -> Result<Self> {
        let st: SvgpState = serde_json::from_str(s)?;
        Self::from_state(&st)
    }

    /// Writes the JSON state to `path`.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        std::fs::write(path, self.to_json()?)?;
        Ok(())
    }

    /// Reads a model saved by [`Svgp::save`].
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }

    fn predict_chunked(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        check_dim(
            "Svgp::predict_f",
            "columns of x",
            self.unit.input_dim(),
            x.ncols(),
        )?;
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        let n = x.nrows();
        let mut mean = Vec::with_capacity(n);
        let mut var = Vec::with_capacity(n);
        let chunk = 2048;
        let mut s = 0;
        while s < n {
            let e = (s + chunk).min(n);
            self.unit
                .forward_with_factor(x.subrows(s, e - s), &mut cache);
            mean.extend_from_slice(&cache.mean);
            var.extend(cache.var.iter().map(|v| v.max(0.0)));
            s = e;
        }
        Ok((mean, var))
    }
}

/// Serialisable state of one unit (natural kernel values, `Z` and `S` row by row; `S` stores
/// only its lower triangle: row i has i + 1 entries).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnitState {
    /// Kernel with its hyperparameters.
    pub kernel: KernelSpec,
    /// Inducing inputs, one row per point.
    pub inducing: Vec<Vec<f64>>,
    /// Whitened variational mean.
    pub q_mu: Vec<f64>,
    /// Lower triangle of `S`, row by row.
    pub q_sqrt: Vec<Vec<f64>>,
    /// Prior mean.
    pub mean: MeanSpec,
    /// Jitter.
    pub jitter: f64,
}

impl UnitState {
    /// State of `u`.
    pub fn from_unit_ref(u: &SvgpUnit) -> Self {
        let m = u.num_inducing();
        UnitState {
            kernel: u.kernel.spec(),
            inducing: (0..m)
                .map(|i| (0..u.input_dim()).map(|d| u.z[(i, d)]).collect())
                .collect(),
            q_mu: u.q_mu.clone(),
            q_sqrt: (0..m)
                .map(|i| (0..=i).map(|j| u.q_sqrt[(i, j)]).collect())
                .collect(),
            mean: u.mean.spec(),
            jitter: u.jitter,
        }
    }

    /// Rebuilds (and validates) the unit.
    pub fn to_unit(&self) -> Result<SvgpUnit> {
        let m = self.inducing.len();
        let d = self.inducing.first().map_or(0, |r| r.len());
        if self.inducing.iter().any(|r| r.len() != d) {
            return Err(GpError::Serde("inducing rows of unequal length".into()));
        }
        if self.q_sqrt.len() != m
            || self
                .q_sqrt
                .iter()
                .enumerate()
                .any(|(i, r)| r.len() != i + 1)
        {
            return Err(GpError::Serde(
                "q_sqrt must hold the lower triangle row by row".into(),
            ));
        }
        let kernel = self.kernel.build_for_dim(d)?;
        let unit = SvgpUnit {
            kernel,
            z: Mat::from_fn(m, d, |i, k| self.inducing[i][k]),
            q_mu: self.q_mu.clone(),
            q_sqrt: Mat::from_fn(m, m, |i, j| if i >= j { self.q_sqrt[i][j] } else { 0.0 }),
            mean: self.mean.build()?,
            jitter: self.jitter,
        };
        unit.validate()?;
        Ok(unit)
    }
}

/// Serialisable state of an [`Svgp`] (`"model": "svgp"` tags it in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SvgpState {
    /// Always `"svgp"`.
    pub model: String,
    /// The configuration it was built with.
    pub config: SvgpConfig,
    /// The variational unit.
    pub unit: UnitState,
    /// Likelihood noise variance σ².
    pub noise: f64,
}

impl SvgpState {
    fn from_unit(u: &SvgpUnit, noise: f64, config: &SvgpConfig) -> Self {
        SvgpState {
            model: "svgp".into(),
            config: config.clone(),
            unit: UnitState::from_unit_ref(u),
            noise,
        }
    }
}

impl GpModel for Svgp {
    fn input_dim(&self) -> usize {
        self.unit.input_dim()
    }

    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        self.predict_chunked(x)
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, mut v) = self.predict_chunked(x)?;
        let noise = self.noise();
        for vi in &mut v {
            *vi += noise;
        }
        Ok((m, v))
    }

    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        check_dim(
            "Svgp::predict_f_full_cov",
            "columns of x",
            self.unit.input_dim(),
            x.ncols(),
        )?;
        let mut cache = UnitCache::default();
        self.unit.forward(x, &mut cache)?;
        let cov = self.unit.full_cov(x, &cache);
        Ok((cache.mean.clone(), cov))
    }

    fn n_params(&self) -> usize {
        self.unit.n_params() + self.likelihood.n_params()
    }

    fn params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.n_params());
        self.unit.params_into(&mut p);
        p.extend(self.likelihood.params());
        p
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_dim(
            "Svgp::set_params",
            "number of parameters",
            self.n_params(),
            p.len(),
        )?;
        let used = self.unit.set_params_from(p);
        self.likelihood.set_params(&p[used..]);
        Ok(())
    }

    fn param_names(&self) -> Vec<String> {
        let mut n = self.unit.param_names("");
        n.extend(
            self.likelihood
                .param_names()
                .into_iter()
                .map(|s| format!("likelihood.{s}")),
        );
        n
    }
}

impl Svgp {
    /// The ELBO gradient as a flat vector in the [`GpModel::params`] order (for tests and
    /// generic optimisers).
    pub fn flat_grad(&self, g: &SvgpGrad) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.n_params());
        self.unit.grad_into(&g.unit, &mut out);
        out.extend_from_slice(&g.likelihood);
        out
    }
}

/// `NonFinite { what }` if any value is NaN or infinite.
pub(crate) fn check_finite(what: &str, v: impl IntoIterator<Item = f64>) -> Result<()> {
    if v.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(GpError::NonFinite {
            what: what.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem() -> (Svgp, Mat<f64>, Vec<f64>) {
        let n = 60;
        let x = Mat::from_fn(n, 2, |i, d| ((i * (d + 3)) % 17) as f64 / 8.0 - 1.0);
        let y: Vec<f64> = (0..n)
            .map(|i| (x[(i, 0)] * 2.0).sin() + x[(i, 1)])
            .collect();
        let cfg = SvgpConfig {
            num_inducing: 23,
            lr: 0.05,
            inducing_init: InducingInit::RandomSubset,
            ..SvgpConfig::default()
        };
        let mut gp = Svgp::new(&cfg, x.as_ref(), &y).expect("svgp");
        for _ in 0..3 {
            gp.step(x.as_ref(), &y, n).expect("step");
        }
        (gp, x, y)
    }

    /// `step` (KL gradient of S folded into the Adam pass, S̄ overwritten instead of cleared)
    /// takes exactly the step that `elbo_and_grad` + a plain Adam pass over its gradient takes.
    #[test]
    fn fused_step_equals_gradient_then_adam() {
        let (mut a, x, y) = problem();
        let mut b = a.clone();
        let n = x.nrows();
        let ea = a.step(x.as_ref(), &y, n).expect("step");
        let (eb, g) = b.elbo_and_grad(x.as_ref(), &y, n).expect("grad");
        let g = g.clone();
        assert_eq!(ea, eb);
        let mut adam = b.adam.take().expect("adam state");
        adam.begin();
        b.unit
            .visit_params(&g.unit, &mut |p, gr| adam.ascend_block(p, gr));
        let mut lp = b.likelihood.params();
        adam.ascend_block(&mut lp, &g.likelihood);
        b.likelihood.set_params(&lp);
        assert_eq!(a.params(), b.params());
        // and the q_sqrt gradient buffer of the fused path holds the data term's S̄ only
        let m = a.num_inducing();
        let (_, g2) = a.elbo_and_grad(x.as_ref(), &y, n).expect("grad");
        for j in 0..m {
            for i in 0..j {
                assert_eq!(g2.unit.q_sqrt[(i, j)], 0.0);
            }
        }
    }
}
