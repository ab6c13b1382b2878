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
//!
//! ```
//! use gprl_gp::dgp::{DeepGp, DeepGpConfig};
//! use gprl_gp::GpModel;
//! let x = faer::Mat::from_fn(30, 1, |i, _| i as f64 / 30.0);
//! let y: Vec<f64> = (0..30).map(|i| if i < 15 { 1.0 } else { -1.0 }).collect();
//! // two layers (one hidden layer of 2 units), checked by DeepGpConfig::validate in DeepGp::new
//! let cfg = DeepGpConfig {
//!     num_layers: 2,
//!     hidden_units: 2,
//!     num_inducing: 8,
//!     num_samples: 3,
//!     iters: 60,
//!     lr: 0.05,
//!     ..DeepGpConfig::default()
//! };
//! let mut gp = DeepGp::new(&cfg, x.as_ref(), &y)?;
//! let report = gp.fit(x.as_ref(), &y)?; // Monte Carlo negative ELBO, nats
//! assert!(report.objective < report.initial_objective);
//! let p = gp.predict_f(x.as_ref())?; // moments of the S-sample mixture (repeatable)
//! assert_eq!(p.mean.len(), 30);
//! assert!(p.var.iter().all(|&v| v >= 0.0));
//! // save / load: the same model, bit for bit
//! let back = DeepGp::from_json(&gp.to_json()?)?;
//! assert_eq!(back.params(), gp.params());
//! assert_eq!(back.predict_f(x.as_ref())?, p);
//! // a wrong width is a typed error
//! let bad = faer::Mat::<f64>::zeros(2, 4);
//! assert!(matches!(gp.predict_f(bad.as_ref()), Err(gprl_gp::GpError::ShapeMismatch { .. })));
//! # Ok::<(), gprl_gp::GpError>(())
//! ```
//!
//! Layout, one file per verb (as [`crate::exact`]): [`DeepGpConfig`] in `config.rs`;
//! construction ([`DeepGp::new`], [`DeepGp::from_layers`]) in `init.rs`; the sampled forward pass
//! in `forward.rs`; the ELBO and its reverse pass in `objective.rs`; Adam ([`DeepGp::step`],
//! [`DeepGp::fit`]) in `fit.rs`; the `Kzz` factors ([`DgpFactors`]) in `factor.rs`; moments and
//! the [`GpModel`](crate::GpModel) implementation in `predict.rs`; joint draws in `sample.rs`; JSON in `io.rs`.
//! This file holds what the model is: its state and accessors.

mod config;
mod factor;
mod fit;
mod forward;
mod init;
mod io;
mod objective;
mod predict;
mod sample;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

use faer::Mat;
use rand_chacha::ChaCha8Rng;

pub use config::{DeepGpConfig, DgpPrediction};
pub use factor::DgpFactors;

use crate::error::Result;
use crate::likelihood::Gaussian;
use crate::optim::Adam;
use crate::svgp::{SvgpUnit, UnitCache, UnitGrad};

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
    adam: Option<Adam>,
    grads: Vec<Vec<UnitGrad>>,
    pass: Pass,
    rng: ChaCha8Rng,
    /// Bumped at every parameter change (so stale [`DgpFactors`] are refused).
    version: u64,
}

impl DeepGp {
    /// The layers of units, read-only.
    pub fn layers(&self) -> &[Vec<SvgpUnit>] {
        &self.layers
    }

    /// The configuration.
    pub fn config(&self) -> &DeepGpConfig {
        &self.config
    }

    /// Likelihood noise variance.
    pub fn noise(&self) -> f64 {
        self.likelihood.variance()
    }

    /// Sets the noise variance (> 1e-6, the likelihood's lower bound; `InvalidConfig`
    /// otherwise, the model unchanged).
    pub fn set_noise(&mut self, v: f64) -> Result<()> {
        self.likelihood.set_variance(v)?;
        self.version += 1;
        Ok(())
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
    /// ...) and `likelihood.variance` (see [`GpModel::hyperparameters`](crate::GpModel)).
    pub(crate) fn hyperparameter_map(&self) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for (l, units) in self.layers.iter().enumerate() {
            for (j, u) in units.iter().enumerate() {
                u.hyperparameters_into(&format!("layer{l}.unit{j}."), &mut out);
            }
        }
        out.insert("likelihood.variance".into(), self.noise());
        out
    }

    /// Sum of the units' KL divergences.
    pub fn kl(&self) -> f64 {
        self.layers.iter().flatten().map(|u| u.kl()).sum()
    }
}
