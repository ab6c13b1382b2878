//! The configuration of a deep GP ([`DeepGpConfig`]) and its prediction mode ([`DgpPrediction`]).

use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result};
use crate::svgp::InducingInit;

/// Configuration of a [`DeepGp`](super::DeepGp) (serde; every field has a default).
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
    /// Adam steps taken by [`DeepGp::fit`](super::DeepGp::fit) (default 1000).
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
    /// How [`GpModel::predict_f`](crate::GpModel::predict_f) / [`DeepGp::predict_f_with`](super::DeepGp::predict_f_with) form the predictive moments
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
        self.check_size(0, 0)
    }

    /// Refuses (with [`GpError::InvalidConfig`], before allocating) a model whose buffers on
    /// `n` training rows of `d` inputs would exceed [`crate::MEMORY_LIMIT_BYTES`]: per unit the
    /// M × M factors with gradients and Adam moments and the M × D_in inducing inputs, and per
    /// layer the S Monte Carlo propagations of a (mini)batch (one layer at a time), and the
    /// objective trace of `iters` steps.
    pub fn check_size(&self, n: usize, d: usize) -> Result<()> {
        let (l, h, m) = (
            self.num_layers as f64,
            self.hidden_units as f64,
            self.num_inducing as f64,
        );
        let units = (l - 1.0) * h + 1.0;
        let width = h.max(d as f64);
        let b = if self.batch_size == 0 {
            n
        } else {
            self.batch_size.min(n)
        } as f64;
        let s = self.num_samples.max(self.elbo_samples()) as f64;
        let params = units * (8.0 * m * m + 4.0 * m * width);
        let batch = s * b * (2.0 * m + 4.0 * width);
        crate::error::check_size(
            || {
                let data = crate::error::on_rows(n, d);
                format!(
                    "a deep GP with {} layers of {} hidden units and {} inducing points{data}",
                    self.num_layers, self.hidden_units, self.num_inducing
                )
            },
            params + batch + self.iters as f64,
        )
    }
}
