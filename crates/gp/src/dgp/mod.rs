//! Deep Gaussian process regression with doubly stochastic variational inference (Salimbeni &
//! Deisenroth 2017, "Doubly Stochastic Variational Inference for Deep Gaussian Processes").
//!
//! `L` layers; hidden layer `l` has `H` units, the last layer one unit. Each unit is an
//! independent whitened SVGP ([`SvgpUnit`]: its own inducing inputs, scaled SE-ARD kernel and
//! `q(v)`), as in the thesis' GPyTorch `DeepGPLayer` (batched over the units); Salimbeni &
//! Deisenroth share `Z` and the kernel across a layer's units instead. Hidden units have linear
//! mean functions initialised to the identity when the dimensions match, else to the PCA
//! projection of the layer's inputs (zero-padded identity when widening), as the paper does; the
//! last layer has a constant mean at the target mean. Hidden `q(v)` start at `S = 1e-5·I`
//! (paper's "inner layers almost deterministic"); `Z` of layer `l + 1` is `Z` of layer `l` pushed
//! through the mean projection.
//!
//! ELBO with `S` Monte Carlo samples propagated by the reparameterisation trick,
//! `F_l = μ_l(F_{l−1}) + √σ²_l(F_{l−1}) ∘ ε_l` (marginals per point, as in the paper):
//! `(N/B)(1/S) Σ_s Σ_b E_{q(f_L)}[log p(y_b | f_L)] − Σ_units KL`. The gradient is exact for the
//! drawn `ε` (analytic reverse through every unit, chained through `∂/∂X`). The first layer's
//! inputs are the same for every sample, so it is evaluated once on the B rows.
//!
//! Prediction: the `S`-component Gaussian mixture of the final layer (its mean and variance).
//! Joint draws for Thompson sampling propagate one *joint* sample per layer over all query points.

use faer::{Mat, MatRef, Side};
use rand::rngs::StdRng;
use rand::{RngCore, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{check_dim, GpError, Result};
use crate::kernels::KernelSpec;
use crate::likelihood::{Gaussian, Likelihood};
use crate::mean::MeanSpec;
use crate::model::{gaussian_log_density, sample_mvn, GpModel};
use crate::svgp::{
    check_finite, init_inducing, AdamParams, AdamState, InducingInit, SvgpUnit, UnitCache,
    UnitGrad, UnitState,
};

/// Configuration of a [`DeepGp`] (serde; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DeepGpConfig {
    /// Total number of layers L, the output layer included (default 2). L = 1 is an SVGP.
    pub num_layers: usize,
    /// Units per hidden layer H (default 5).
    pub hidden_units: usize,
    /// Inducing points per unit M (default 128).
    pub num_inducing: usize,
    /// Monte Carlo samples S in prediction, and in the ELBO unless `train_samples` is set
    /// (default 10, the thesis').
    pub num_samples: usize,
    /// Monte Carlo samples in the training ELBO, if different from `num_samples` (default: the
    /// same). Doubly stochastic VI is unbiased for any S ≥ 1; Salimbeni & Deisenroth train with
    /// S = 1.
    pub train_samples: Option<usize>,
    /// Adam steps taken by [`DeepGp::fit`] (default 1000).
    pub iters: usize,
    /// Minibatch size; 0 means full batch (default 0).
    pub batch_size: usize,
    /// Adam learning rate (default 0.01).
    pub lr: f64,
    /// Seed of the initialisation, the minibatch order and the Monte Carlo draws (default 0).
    pub seed: u64,
    /// Absolute jitter of every unit (default 1e-6).
    pub jitter: f64,
    /// Initial likelihood noise variance (default 0.1).
    pub init_noise: f64,
    /// Whether the noise is learned (default true).
    pub learn_noise: bool,
    /// Initial `S = c·I` of the hidden units (default 1e-5, Salimbeni & Deisenroth).
    pub hidden_q_sqrt_init: f64,
    /// Initial kernel lengthscale of every unit (default 1).
    pub lengthscale: f64,
    /// Initial kernel variance of every unit (default 1).
    pub kernel_variance: f64,
    /// Initial kernel variance of the output unit, if different from `kernel_variance` (default:
    /// the same). Lets the output layer start at the scale of the targets while the hidden
    /// layers stay close to their mean functions.
    pub output_kernel_variance: Option<f64>,
    /// Inducing-point initialisation of the first layer (default k-means).
    pub inducing_init: InducingInit,
    /// How [`GpModel::predict_f`] / [`DeepGp::predict_f_with`] form the predictive moments
    /// (default: the `S`-sample Monte Carlo mixture). Joint draws are unaffected.
    pub prediction: DgpPrediction,
}

/// How a deep GP's predictive mean and variance are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DgpPrediction {
    /// Moments of the mixture of `S` Gaussians, each from one draw through the hidden layers
    /// (Salimbeni & Deisenroth 2017, eq. 9). The draws come from a fixed seed, so the same row
    /// of a call always gets the same hidden-layer noise.
    #[default]
    MonteCarlo,
    /// Each hidden layer fed with its predecessor's predictive *mean* (mean propagation, no
    /// sampling): deterministic, one pass. The mean is a first-order approximation of the
    /// mixture's; the variance is the output layer's alone (the hidden layers' uncertainty is
    /// dropped). For point estimates such as TD targets and greedy actions, where Monte Carlo
    /// noise would bias a max over actions upward.
    MeanPropagation,
}

impl Default for DeepGpConfig {
    fn default() -> Self {
        DeepGpConfig {
            num_layers: 2,
            hidden_units: 5,
            num_inducing: 128,
            num_samples: 10,
            train_samples: None,
            iters: 1000,
            batch_size: 0,
            lr: 0.01,
            seed: 0,
            jitter: 1e-6,
            init_noise: 0.1,
            learn_noise: true,
            hidden_q_sqrt_init: 1e-5,
            lengthscale: 1.0,
            kernel_variance: 1.0,
            output_kernel_variance: None,
            inducing_init: InducingInit::Kmeans,
            prediction: DgpPrediction::MonteCarlo,
        }
    }
}

impl DeepGpConfig {
    /// Monte Carlo samples of the training ELBO (`train_samples`, else `num_samples`).
    pub fn elbo_samples(&self) -> usize {
        self.train_samples.unwrap_or(self.num_samples)
    }

    /// Checks the values; [`GpError::InvalidConfig`] names the first bad field.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(GpError::InvalidConfig { what });
        if self.num_layers == 0 {
            return bad("num_layers must be at least 1".into());
        }
        if self.num_layers > 1 && self.hidden_units == 0 {
            return bad("hidden_units must be at least 1".into());
        }
        if self.num_inducing == 0 {
            return bad("num_inducing must be at least 1".into());
        }
        if self.num_samples == 0 {
            return bad("num_samples must be at least 1".into());
        }
        if self.train_samples == Some(0) {
            return bad("train_samples must be at least 1".into());
        }
        for (name, v) in [
            ("lr", self.lr),
            ("init_noise", self.init_noise),
            ("hidden_q_sqrt_init", self.hidden_q_sqrt_init),
            ("lengthscale", self.lengthscale),
            ("kernel_variance", self.kernel_variance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be positive and finite, got {v}"));
            }
        }
        if let Some(v) = self.output_kernel_variance {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!(
                    "output_kernel_variance must be positive and finite, got {v}"
                ));
            }
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return bad(format!(
                "jitter must be finite and >= 0, got {}",
                self.jitter
            ));
        }
        Ok(())
    }
}

/// Summary of a [`DeepGp::fit`] run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DgpFitReport {
    /// Adam steps taken.
    pub iters: usize,
    /// Monte Carlo ELBO estimate on the full data before training (nats).
    pub initial_elbo: f64,
    /// The same after training.
    pub final_elbo: f64,
    /// Minibatch ELBO estimate at every step.
    pub trace: Vec<f64>,
}

/// Per-sample final-layer `(means [S][N], variances [S][N])`.
pub type SampleMoments = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Per layer, per unit `(mean [N], variance [N])`.
pub type LayerCurves = Vec<Vec<(Vec<f64>, Vec<f64>)>>;

/// Forward state of one training / prediction pass (buffers reused from call to call).
#[derive(Debug, Clone, Default)]
struct Pass {
    /// Per layer, per unit caches.
    caches: Vec<Vec<UnitCache>>,
    /// Per hidden layer: sampled outputs `F_l [R_l·(S or 1), H]` (rows: sample-major).
    f: Vec<Mat<f64>>,
    /// Per hidden layer: the standard normals used.
    eps: Vec<Mat<f64>>,
    /// Per layer `l ≥ 1`: `∂ELBO/∂(input of layer l)` (index 0 unused).
    dx: Vec<Mat<f64>>,
    /// Reverse-pass scratch: targets repeated per sample, `∂/∂μ`, `∂/∂σ²`.
    yrep: Vec<f64>,
    dmu: Vec<f64>,
    dvar: Vec<f64>,
}

/// Every unit's factor of `Kzz + jitter·I` for repeated predictions and joint draws with the
/// same parameters ([`DeepGp::factor`]); stale once the parameters change. Results computed
/// through it are identical to the unfactored calls (the factor is the same number).
#[derive(Debug, Default)]
pub struct DgpFactors {
    pass: Pass,
    /// Parameter version of the model these factors belong to.
    version: u64,
}

fn ensure(m: &mut Mat<f64>, r: usize, c: usize) {
    if m.nrows() != r || m.ncols() != c {
        *m = Mat::zeros(r, c);
    }
}

/// A deep GP; see the module docs.
#[derive(Debug, Clone)]
pub struct DeepGp {
    layers: Vec<Vec<SvgpUnit>>,
    likelihood: Gaussian,
    config: DeepGpConfig,
    adam: Option<AdamState>,
    grads: Vec<Vec<UnitGrad>>,
    pass: Pass,
    rng: StdRng,
    /// Bumped at every parameter change (so stale [`DgpFactors`] are refused).
    version: u64,
}

/// PCA / identity projection `W [d_in, d_out]` (Salimbeni & Deisenroth's initialisation): identity
/// when `d_in == d_out`, the top right singular vectors of `x` when narrowing, `[I; 0]` when widening.
fn projection(x: MatRef<'_, f64>, d_out: usize) -> Result<Mat<f64>> {
    let d_in = x.ncols();
    if d_in <= d_out {
        return Ok(Mat::from_fn(
            d_in,
            d_out,
            |i, j| if i == j { 1.0 } else { 0.0 },
        ));
    }
    let xtx = crate::linalg::mm_tn(x, x);
    let evd = xtx
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| GpError::InvalidConfig {
            what: format!("PCA initialisation failed: {e:?}"),
        })?;
    let u = evd.U();
    // eigenvalues ascending: take the last d_out columns, largest first
    Ok(Mat::from_fn(d_in, d_out, |i, j| u[(i, d_in - 1 - j)]))
}

impl DeepGp {
    /// A deep GP initialised from training data (see the module docs for the scheme).
    pub fn new(config: &DeepGpConfig, x: MatRef<'_, f64>, y: &[f64]) -> Result<Self> {
        config.validate()?;
        check_dim("DeepGp::new", "len(y) vs rows of x", x.nrows(), y.len())?;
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
        let mut rng = StdRng::seed_from_u64(config.seed);
        let m = config.num_inducing;
        // data propagated through the mean projections (at most 5000 rows)
        let rows = x.nrows().min(5000);
        let mut xl = x.subrows(0, rows).to_owned();
        let mut z = init_inducing(x, m, config.inducing_init, &mut rng);
        let mut layers = Vec::with_capacity(config.num_layers);
        let ybar = y.iter().sum::<f64>() / y.len() as f64;
        for l in 0..config.num_layers {
            let d_in = xl.ncols();
            let last = l + 1 == config.num_layers;
            let d_out = if last { 1 } else { config.hidden_units };
            let variance = if last {
                config
                    .output_kernel_variance
                    .unwrap_or(config.kernel_variance)
            } else {
                config.kernel_variance
            };
            let kernel = KernelSpec::scaled_se(d_in, config.lengthscale, variance).build()?;
            let mut units = Vec::with_capacity(d_out);
            if last {
                let unit = SvgpUnit {
                    kernel,
                    z: z.clone(),
                    q_mu: vec![0.0; m],
                    q_sqrt: Mat::identity(m, m),
                    mean: MeanSpec::Constant { value: ybar }.build()?,
                    jitter: config.jitter,
                };
                unit.validate()?;
                units.push(unit);
            } else {
                let w = projection(xl.as_ref(), d_out)?;
                for j in 0..d_out {
                    let weights: Vec<f64> = (0..d_in).map(|i| w[(i, j)]).collect();
                    let unit = SvgpUnit {
                        kernel: kernel.clone(),
                        z: z.clone(),
                        q_mu: vec![0.0; m],
                        q_sqrt: Mat::from_fn(m, m, |i, k| {
                            if i == k {
                                config.hidden_q_sqrt_init
                            } else {
                                0.0
                            }
                        }),
                        mean: MeanSpec::Linear { weights, bias: 0.0 }.build()?,
                        jitter: config.jitter,
                    };
                    unit.validate()?;
                    units.push(unit);
                }
                xl = crate::linalg::mm(xl.as_ref(), w.as_ref());
                z = crate::linalg::mm(z.as_ref(), w.as_ref());
            }
            layers.push(units);
        }
        let mut likelihood = Gaussian::new(config.init_noise)?;
        likelihood.set_trainable(config.learn_noise);
        Self::from_layers(config, layers, likelihood)
    }

    /// A deep GP from explicit units (layer by layer; the last layer must have one unit and
    /// each layer's input dimension must equal the previous layer's unit count).
    pub fn from_layers(
        config: &DeepGpConfig,
        layers: Vec<Vec<SvgpUnit>>,
        likelihood: Gaussian,
    ) -> Result<Self> {
        config.validate()?;
        if layers.is_empty() || layers.last().is_none_or(|l| l.len() != 1) {
            return Err(GpError::InvalidConfig {
                what: "a deep GP needs layers and a single-unit last layer".into(),
            });
        }
        for (l, units) in layers.iter().enumerate() {
            if units.is_empty() {
                return Err(GpError::InvalidConfig {
                    what: format!("layer {l} has no units"),
                });
            }
            let d_in = units[0].input_dim();
            for u in units {
                u.validate()?;
                check_dim(
                    "DeepGp::from_layers",
                    "unit input dimension within a layer",
                    d_in,
                    u.input_dim(),
                )?;
            }
            if l > 0 {
                check_dim(
                    "DeepGp::from_layers",
                    "input dimension vs previous layer's units",
                    layers[l - 1].len(),
                    d_in,
                )?;
            }
        }
        let grads = layers
            .iter()
            .map(|units| units.iter().map(UnitGrad::zeros_like).collect())
            .collect();
        Ok(DeepGp {
            layers,
            likelihood,
            config: config.clone(),
            adam: None,
            grads,
            pass: Pass::default(),
            rng: StdRng::seed_from_u64(config.seed.wrapping_add(0xd9)),
            version: 0,
        })
    }

    /// The layers of units.
    pub fn layers(&self) -> &[Vec<SvgpUnit>] {
        &self.layers
    }

    /// Mutable layers (resets the optimiser).
    pub fn layers_mut(&mut self) -> &mut [Vec<SvgpUnit>] {
        self.adam = None;
        self.version += 1;
        &mut self.layers
    }

    /// The configuration.
    pub fn config(&self) -> &DeepGpConfig {
        &self.config
    }

    /// Likelihood noise variance.
    pub fn noise(&self) -> f64 {
        self.likelihood.variance()
    }

    /// Sets the noise variance.
    pub fn set_noise(&mut self, v: f64) -> Result<()> {
        self.likelihood.set_variance(v)
    }

    /// Fixes or frees the noise (resets Adam when it changes the parameter count).
    pub fn set_learn_noise(&mut self, learn: bool) {
        if learn != self.likelihood.trainable() {
            self.adam = None;
        }
        self.likelihood.set_trainable(learn);
        self.config.learn_noise = learn;
    }

    /// Hyperparameters of every unit in natural units (`"layer{l}.unit{j}.kernel.variance"`,
    /// ...) and `likelihood.variance`.
    pub fn hyperparameters(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        for (l, units) in self.layers.iter().enumerate() {
            for (j, u) in units.iter().enumerate() {
                out.extend(u.hyperparameters(&format!("layer{l}.unit{j}.")));
            }
        }
        out.push(("likelihood.variance".into(), self.noise()));
        out
    }

    /// Sum of the units' KL divergences.
    pub fn kl(&self) -> f64 {
        self.layers.iter().flatten().map(|u| u.kl()).sum()
    }

    /// Forward pass with standard normals drawn from `rng` (`s` samples). Leaves the final
    /// layer's (mean, var) over `rows·s` rows (`rows` if there is a single layer), sample-major,
    /// in `pass.caches[L−1][0]`. With `factored`, the caches already hold every unit's `Kzz`
    /// factor ([`DeepGp::factor`]) and it is reused instead of recomputed.
    fn forward(
        &self,
        x: MatRef<'_, f64>,
        s: usize,
        pass: &mut Pass,
        rng: &mut dyn RngCore,
        factored: bool,
        noise: bool,
    ) -> Result<()> {
        check_dim(
            "DeepGp",
            "columns of x",
            self.layers[0][0].input_dim(),
            x.ncols(),
        )?;
        let nl = self.layers.len();
        pass.caches.resize_with(nl, Vec::new);
        pass.f
            .resize_with(nl.saturating_sub(1), || Mat::zeros(0, 0));
        pass.eps
            .resize_with(nl.saturating_sub(1), || Mat::zeros(0, 0));
        let b = x.nrows();
        for l in 0..nl {
            let units = &self.layers[l];
            if factored && pass.caches[l].len() != units.len() {
                return Err(GpError::InvalidConfig {
                    what: "DeepGp: factors do not match the layers".into(),
                });
            }
            pass.caches[l].resize_with(units.len(), UnitCache::default);
            {
                let (prev, _) = pass.f.split_at(l);
                let input: MatRef<'_, f64> = if l == 0 { x } else { prev[l - 1].as_ref() };
                for (u, c) in units.iter().zip(pass.caches[l].iter_mut()) {
                    if factored {
                        u.forward_with_factor(input, c);
                    } else {
                        u.forward(input, c)?;
                    }
                }
            }
            if l + 1 < nl {
                let rows_in = if l == 0 { b } else { b * s };
                let h = units.len();
                ensure(&mut pass.f[l], b * s, h);
                ensure(&mut pass.eps[l], b * s, h);
                for j in 0..h {
                    let c = &pass.caches[l][j];
                    let ec = pass.eps[l].col_as_slice_mut(j);
                    for v in ec.iter_mut() {
                        *v = if noise {
                            StandardNormal.sample(rng)
                        } else {
                            0.0
                        };
                    }
                    let fc = pass.f[l].col_as_slice_mut(j);
                    for r in 0..b * s {
                        let src = if rows_in == b { r % b } else { r };
                        fc[r] = c.mean[src] + c.var[src].max(1e-12).sqrt() * ec[r];
                    }
                }
            }
        }
        Ok(())
    }

    /// Monte Carlo ELBO on a batch out of `n_total` points, its gradient in the internal buffers.
    fn elbo_grad_inner(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        with_grad: bool,
    ) -> Result<(f64, Vec<f64>)> {
        check_dim("DeepGp", "len(y) vs rows of x", x.nrows(), y.len())?;
        if x.nrows() == 0 {
            return Err(GpError::InvalidConfig {
                what: "DeepGp: empty batch".into(),
            });
        }
        let s = self.config.elbo_samples();
        let b = x.nrows();
        let nl = self.layers.len();
        let mut pass = std::mem::take(&mut self.pass);
        let mut rng = self.rng.clone();
        let r = self.forward(x, s, &mut pass, &mut rng, false, true);
        self.rng = rng;
        if let Err(e) = r {
            self.pass = pass;
            return Err(e);
        }
        let rows = if nl == 1 { b } else { b * s };
        let reps = rows / b;
        pass.yrep.clear();
        pass.yrep.extend((0..rows).map(|r| y[r % b]));
        let fc = &pass.caches[nl - 1][0];
        let ve = self
            .likelihood
            .variational_expectations(&pass.yrep, &fc.mean, &fc.var);
        let scale = n_total as f64 / (b * reps) as f64;
        let elbo = scale * ve.value - self.kl();
        if !with_grad {
            self.pass = pass;
            return Ok((elbo, Vec::new()));
        }
        for g in self.grads.iter_mut().flatten() {
            g.clear();
        }
        let Pass {
            caches,
            f,
            eps,
            dx: dxs,
            dmu,
            dvar,
            ..
        } = &mut pass;
        dmu.clear();
        dmu.extend(ve.d_mean.iter().map(|g| scale * g));
        dvar.clear();
        dvar.extend(ve.d_var.iter().map(|g| scale * g));
        let lik_grad: Vec<f64> = ve.d_params.iter().map(|g| scale * g).collect();
        dxs.resize_with(nl, || Mat::zeros(0, 0));
        // reverse through the layers; dxs[l] = ∂/∂(input of layer l), l ≥ 1
        for l in (0..nl).rev() {
            let units = &self.layers[l];
            let rows_in = if l == 0 { b } else { b * s };
            let input: MatRef<'_, f64> = if l == 0 { x } else { f[l - 1].as_ref() };
            let (below, above) = dxs.split_at_mut(l + 1);
            let mut dx = if l > 0 {
                let m = &mut below[l];
                ensure(m, rows_in, input.ncols());
                m.fill(0.0);
                Some(m)
            } else {
                None
            };
            if l + 1 == nl {
                units[0].backward(
                    input,
                    &mut caches[l][0],
                    dmu,
                    dvar,
                    &mut self.grads[l][0],
                    dx.as_mut().map(|m| m.as_mut()),
                );
            } else {
                let df = &above[0];
                for (j, u) in units.iter().enumerate() {
                    let c = &mut caches[l][j];
                    dmu.clear();
                    dmu.resize(rows_in, 0.0);
                    dvar.clear();
                    dvar.resize(rows_in, 0.0);
                    let dfc = df.col_as_slice(j);
                    let ec = eps[l].col_as_slice(j);
                    for r in 0..b * s {
                        let src = if rows_in == b { r % b } else { r };
                        let sd = c.var[src].max(1e-12).sqrt();
                        dmu[src] += dfc[r];
                        if c.var[src] > 1e-12 {
                            dvar[src] += dfc[r] * ec[r] * 0.5 / sd;
                        }
                    }
                    u.backward(
                        input,
                        c,
                        dmu,
                        dvar,
                        &mut self.grads[l][j],
                        dx.as_mut().map(|m| m.as_mut()),
                    );
                }
            }
        }
        for (units, grads) in self.layers.iter().zip(self.grads.iter_mut()) {
            for (u, g) in units.iter().zip(grads.iter_mut()) {
                u.kl_backward(-1.0, g);
            }
        }
        self.pass = pass;
        Ok((elbo, lik_grad))
    }

    /// Monte Carlo ELBO estimate (nats) on a batch out of `n_total` points; draws fresh `ε`
    /// from the model's RNG.
    pub fn elbo(&mut self, x: MatRef<'_, f64>, y: &[f64], n_total: usize) -> Result<f64> {
        Ok(self.elbo_grad_inner(x, y, n_total, false)?.0)
    }

    /// Monte Carlo ELBO and its flat gradient (in [`GpModel::params`] order) with `ε` drawn
    /// from a fresh RNG seeded by `seed` (so that finite differences see the same noise).
    pub fn elbo_and_grad_seeded(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        seed: u64,
    ) -> Result<(f64, Vec<f64>)> {
        let saved = std::mem::replace(&mut self.rng, StdRng::seed_from_u64(seed));
        let r = self.elbo_and_flat_grad(x, y, n_total);
        self.rng = saved;
        r
    }

    /// Monte Carlo ELBO with `ε` from a fresh RNG seeded by `seed`.
    pub fn elbo_seeded(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        seed: u64,
    ) -> Result<f64> {
        let saved = std::mem::replace(&mut self.rng, StdRng::seed_from_u64(seed));
        let r = self.elbo(x, y, n_total);
        self.rng = saved;
        r
    }

    fn elbo_and_flat_grad(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, Vec<f64>)> {
        let (e, lik) = self.elbo_grad_full(x, y, n_total)?;
        let mut out = Vec::with_capacity(self.n_params());
        for (units, grads) in self.layers.iter().zip(&self.grads) {
            for (u, g) in units.iter().zip(grads) {
                u.grad_into(g, &mut out);
            }
        }
        out.extend(lik);
        Ok((e, out))
    }

    fn elbo_grad_full(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, Vec<f64>)> {
        self.elbo_grad_inner(x, y, n_total, true)
    }

    /// One Adam step on the negative Monte Carlo ELBO of a minibatch out of `n_total` points
    /// (persistent optimiser state). Returns the ELBO estimate before the step.
    pub fn step(
        &mut self,
        x_batch: MatRef<'_, f64>,
        y_batch: &[f64],
        n_total: usize,
    ) -> Result<f64> {
        let (elbo, lik) = self.elbo_grad_full(x_batch, y_batch, n_total)?;
        if !elbo.is_finite() {
            return Err(GpError::NonFinite {
                what: "deep GP ELBO".into(),
            });
        }
        let n = self.n_params();
        let mut adam = match self.adam.take() {
            Some(a) if a.len() == n => a,
            _ => AdamState::new(n, AdamParams::with_lr(self.config.lr)),
        };
        adam.begin();
        for (units, grads) in self.layers.iter_mut().zip(&self.grads) {
            for (u, g) in units.iter_mut().zip(grads) {
                u.visit_params(g, &mut |p, gr| adam.ascend_block(p, gr));
            }
        }
        let mut lp = self.likelihood.params();
        adam.ascend_block(&mut lp, &lik);
        self.likelihood.set_params(&lp);
        self.adam = Some(adam);
        self.version += 1;
        Ok(elbo)
    }

    /// Adam steps so far.
    pub fn adam_steps(&self) -> u64 {
        self.adam.as_ref().map_or(0, |a| a.steps())
    }

    /// Drops the Adam state.
    pub fn reset_optimizer(&mut self) {
        self.adam = None;
    }

    /// Sets the learning rate (keeps the moments).
    pub fn set_lr(&mut self, lr: f64) {
        self.config.lr = lr;
        if let Some(a) = self.adam.as_mut() {
            a.hp.lr = lr;
        }
    }

    /// `config.iters` Adam steps (full batch, or shuffled minibatches of `config.batch_size`).
    pub fn fit(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<DgpFitReport> {
        check_dim("DeepGp::fit", "len(y) vs rows of x", x.nrows(), y.len())?;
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
        Ok(DgpFitReport {
            iters: self.config.iters,
            initial_elbo,
            final_elbo,
            trace,
        })
    }

    /// Every unit's `Kzz` factor at the current parameters, for [`DeepGp::predict_samples_with`],
    /// [`DeepGp::predict_f_with`] and [`DeepGp::sample_joint_with`] (valid until the next
    /// parameter change; the `_with` calls refuse stale factors).
    pub fn factor(&self) -> Result<DgpFactors> {
        let caches = self
            .layers
            .iter()
            .map(|units| {
                units
                    .iter()
                    .map(|u| {
                        let mut c = UnitCache::default();
                        u.factor_kzz(&mut c)?;
                        Ok(c)
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let pass = Pass {
            caches,
            ..Pass::default()
        };
        Ok(DgpFactors {
            pass,
            version: self.version,
        })
    }

    fn check_factors(&self, f: &DgpFactors) -> Result<()> {
        if f.version != self.version {
            return Err(GpError::InvalidConfig {
                what: "DeepGp: stale factors (the parameters changed since DeepGp::factor)".into(),
            });
        }
        Ok(())
    }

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
        let mean_prop = self.config.prediction == DgpPrediction::MeanPropagation;
        let s = if mean_prop {
            1
        } else {
            self.config.num_samples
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
            self.forward(xc, s, pass, &mut rng, true, !mean_prop)?;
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

    /// One joint draw of the deep GP's output at the rows of `x`: each layer's units are sampled
    /// jointly over all points (full covariance), and the draw is fed to the next layer.
    pub fn sample_joint_once(&self, x: MatRef<'_, f64>, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        let mut f = self.factor()?;
        self.sample_joint_with(&mut f, x, rng)
    }

    /// [`DeepGp::sample_joint_once`] with precomputed factors (the same draw for the same
    /// `rng` state): O(M² N) per unit instead of an O(M³) factorisation per unit — the cheap
    /// Thompson draw over the actions of a state.
    pub fn sample_joint_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
        rng: &mut dyn RngCore,
    ) -> Result<Vec<f64>> {
        let (mean, cov) = self.joint_final_gaussian(factors, x, rng)?;
        let d = sample_mvn(&mean, cov.as_ref(), 1, rng)?;
        Ok((0..mean.len()).map(|i| d[(0, i)]).collect())
    }

    /// Joint draws through the hidden layers, then the final layer's Gaussian (mean, full cov).
    fn joint_final_gaussian(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
        rng: &mut dyn RngCore,
    ) -> Result<(Vec<f64>, Mat<f64>)> {
        check_dim(
            "DeepGp",
            "columns of x",
            self.layers[0][0].input_dim(),
            x.ncols(),
        )?;
        self.check_factors(factors)?;
        let caches = &mut factors.pass.caches;
        let n = x.nrows();
        let mut input = x.to_owned();
        let nl = self.layers.len();
        for (units, cs) in self.layers[..nl - 1].iter().zip(caches.iter_mut()) {
            let mut next = Mat::<f64>::zeros(n, units.len());
            for (j, (u, c)) in units.iter().zip(cs.iter_mut()).enumerate() {
                u.forward_with_factor(input.as_ref(), c);
                let cov = u.full_cov(input.as_ref(), c);
                let d = sample_mvn(&c.mean, cov.as_ref(), 1, rng)?;
                for i in 0..n {
                    next[(i, j)] = d[(0, i)];
                }
            }
            input = next;
        }
        let u = &self.layers[nl - 1][0];
        let c = &mut caches[nl - 1][0];
        u.forward_with_factor(input.as_ref(), c);
        let cov = u.full_cov(input.as_ref(), c);
        Ok((c.mean.clone(), cov))
    }

    /// The serialisable state.
    pub fn to_state(&self) -> DeepGpState {
        DeepGpState {
            model: "dgp".into(),
            config: self.config.clone(),
            layers: self
                .layers
                .iter()
                .map(|units| units.iter().map(UnitState::from_unit_ref).collect())
                .collect(),
            noise: self.noise(),
        }
    }

    /// Rebuilds a model from its state.
    pub fn from_state(st: &DeepGpState) -> Result<Self> {
        let layers = st
            .layers
            .iter()
            .map(|units| {
                units
                    .iter()
                    .map(|u| u.to_unit())
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let mut lik = Gaussian::new(st.noise)?;
        lik.set_trainable(st.config.learn_noise);
        Self::from_layers(&st.config, layers, lik)
    }

    /// JSON of [`DeepGp::to_state`].
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(&self.to_state())?)
    }

    /// Model from [`DeepGp::to_json`] text.
    pub fn from_json(s: &str) -> Result<Self> {
        let st: DeepGpState = serde_json::from_str(s)?;
        Self::from_state(&st)
    }

    /// Writes the JSON state to `path`.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        std::fs::write(path, self.to_json()?)?;
        Ok(())
    }

    /// Reads a model written by [`DeepGp::save`].
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }
}

/// Serialisable state of a [`DeepGp`] (`"model": "dgp"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeepGpState {
    /// Always `"dgp"`.
    pub model: String,
    /// Configuration.
    pub config: DeepGpConfig,
    /// Units, layer by layer.
    pub layers: Vec<Vec<UnitState>>,
    /// Likelihood noise variance.
    pub noise: f64,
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn toy(num_samples: usize, train_samples: Option<usize>) -> (DeepGp, Mat<f64>, Vec<f64>) {
        let mut rng = StdRng::seed_from_u64(1);
        let n = 40;
        let x: Mat<f64> = Mat::from_fn(n, 3, |_, _| rng.random_range(-2.0..2.0));
        let y: Vec<f64> = (0..n).map(|i| x[(i, 0)].sin() + 0.2 * x[(i, 1)]).collect();
        let cfg = DeepGpConfig {
            num_layers: 3,
            hidden_units: 2,
            num_inducing: 8,
            num_samples,
            train_samples,
            hidden_q_sqrt_init: 0.2,
            inducing_init: InducingInit::RandomSubset,
            ..DeepGpConfig::default()
        };
        let gp = DeepGp::new(&cfg, x.as_ref(), &y).unwrap();
        (gp, x, y)
    }

    /// The factored prediction and joint-draw paths give the numbers of a pass that factors
    /// every unit afresh (the pre-factoring code path).
    #[test]
    fn factored_paths_equal_fresh_factorisations() {
        let (mut gp, x, y) = toy(3, None);
        gp.step(x.as_ref(), &y, 40).unwrap();
        let mut f = gp.factor().unwrap();
        let (means, vars) = gp.predict_samples_with(&mut f, x.as_ref()).unwrap();
        let mut pass = Pass::default();
        let mut rng = StdRng::seed_from_u64(gp.config.seed.wrapping_add(0x9e37));
        gp.forward(x.as_ref(), 3, &mut pass, &mut rng, false, true)
            .unwrap();
        let fc = &pass.caches[2][0];
        for k in 0..3 {
            for r in 0..40 {
                assert_eq!(means[k][r], fc.mean[k * 40 + r]);
                assert_eq!(vars[k][r], fc.var[k * 40 + r].max(0.0));
            }
        }
        // joint draw: fresh unit forwards, full covariances and draws layer by layer
        let xs = x.subrows(0, 4);
        let mut r1 = StdRng::seed_from_u64(9);
        let mut r2 = r1.clone();
        let got = gp.sample_joint_with(&mut f, xs, &mut r1).unwrap();
        let mut input = xs.to_owned();
        for units in &gp.layers()[..2] {
            let mut next = Mat::<f64>::zeros(4, units.len());
            for (j, u) in units.iter().enumerate() {
                let mut c = UnitCache::default();
                u.forward(input.as_ref(), &mut c).unwrap();
                let cov = u.full_cov(input.as_ref(), &c);
                let d = sample_mvn(&c.mean, cov.as_ref(), 1, &mut r2).unwrap();
                for i in 0..4 {
                    next[(i, j)] = d[(0, i)];
                }
            }
            input = next;
        }
        let u = &gp.layers()[2][0];
        let mut c = UnitCache::default();
        u.forward(input.as_ref(), &mut c).unwrap();
        let cov = u.full_cov(input.as_ref(), &c);
        let d = sample_mvn(&c.mean, cov.as_ref(), 1, &mut r2).unwrap();
        for i in 0..4 {
            assert_eq!(got[i], d[(0, i)]);
        }
        // a parameter change makes the factors stale
        gp.step(x.as_ref(), &y, 40).unwrap();
        assert!(matches!(
            gp.predict_f_with(&mut f, x.as_ref()),
            Err(GpError::InvalidConfig { .. })
        ));
    }

    /// Mean propagation: the output layer's moments with every hidden layer fed its
    /// predecessor's mean, i.e. the last layer of [`DeepGp::predict_layers`]; deterministic, and
    /// it leaves joint draws alone.
    #[test]
    fn mean_propagation_feeds_the_hidden_means() {
        let (mut gp, x, y) = toy(4, Some(1));
        for _ in 0..5 {
            gp.step(x.as_ref(), &y, 40).unwrap();
        }
        let (mc_mean, _) = gp.predict_f(x.as_ref()).unwrap();
        let mut r1 = StdRng::seed_from_u64(3);
        let draw_mc = gp.sample_joint_once(x.subrows(0, 3), &mut r1).unwrap();
        gp.config.prediction = DgpPrediction::MeanPropagation;
        let (mean, var) = gp.predict_f(x.as_ref()).unwrap();
        let layers = gp.predict_layers(x.as_ref()).unwrap();
        let (lm, lv) = &layers[2][0];
        for i in 0..40 {
            assert!(
                (mean[i] - lm[i]).abs() <= 1e-12 * (1.0 + lm[i].abs()),
                "{i}"
            );
            assert!((var[i] - lv[i]).abs() <= 1e-12 * (1.0 + lv[i].abs()), "{i}");
        }
        // not the Monte Carlo mixture (the hidden layers are not deterministic here)
        assert!(mean.iter().zip(&mc_mean).any(|(a, b)| (a - b).abs() > 1e-6));
        assert_eq!(gp.predict_f(x.as_ref()).unwrap().0, mean);
        let mut r2 = StdRng::seed_from_u64(3);
        assert_eq!(
            gp.sample_joint_once(x.subrows(0, 3), &mut r2).unwrap(),
            draw_mc
        );
    }

    /// `train_samples` sets the ELBO's S (and only it); 0 is refused.
    #[test]
    fn train_samples_sets_the_elbo_sample_count() {
        let (mut a, x, y) = toy(5, Some(1));
        let (mut b, _, _) = toy(1, None);
        assert_eq!(
            a.elbo_seeded(x.as_ref(), &y, 40, 7).unwrap(),
            b.elbo_seeded(x.as_ref(), &y, 40, 7).unwrap()
        );
        let (pa, _) = a.predict_samples(x.as_ref()).unwrap();
        assert_eq!(pa.len(), 5);
        let bad = DeepGpConfig {
            train_samples: Some(0),
            ..DeepGpConfig::default()
        };
        assert!(matches!(bad.validate(), Err(GpError::InvalidConfig { .. })));
        for v in [0.0, -1.0, f64::NAN] {
            let bad = DeepGpConfig {
                output_kernel_variance: Some(v),
                ..DeepGpConfig::default()
            };
            assert!(matches!(bad.validate(), Err(GpError::InvalidConfig { .. })));
        }
    }
}
