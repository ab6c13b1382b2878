//! The configuration of an SVGP ([`SvgpConfig`]) and its prior-mean choice ([`MeanKind`]).

use serde::{Deserialize, Serialize};

use super::InducingInit;
use crate::error::{GpError, Result};
use crate::kernels::KernelSpec;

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

/// Configuration of an [`Svgp`](super::Svgp) (serde; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SvgpConfig {
    /// Number of inducing points M (default 128).
    pub num_inducing: usize,
    /// Adam steps taken by [`Svgp::fit`](super::Svgp::fit) (default 1000).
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
        self.check_size(0, 0)
    }

    /// Refuses (with [`GpError::InvalidConfig`], before allocating) a model whose buffers on
    /// `n` training rows of `d` inputs would exceed [`crate::MEMORY_LIMIT_BYTES`]: the M × M
    /// factors with their gradients and Adam moments, the M × D inducing inputs, and the
    /// B × M cross-covariances of a (mini)batch, and the objective trace of `iters` steps.
    pub fn check_size(&self, n: usize, d: usize) -> Result<()> {
        let m = self.num_inducing as f64;
        let b = if self.batch_size == 0 {
            n
        } else {
            self.batch_size.min(n)
        } as f64;
        crate::error::check_size(
            || {
                let data = crate::error::on_rows(n, d);
                format!("an SVGP with {} inducing points{data}", self.num_inducing)
            },
            8.0 * m * m + 4.0 * m * d as f64 + 4.0 * b * (m + d as f64) + self.iters as f64,
        )
    }
}
