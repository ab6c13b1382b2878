//! The feature map `φ_ϑ(x) = [h_ϑ(x), 1]`: the last hidden layer of a [`gprl_nn::Mlp`] (in
//! `f64`) plus a constant bias feature, and the standardisation of inputs and targets.

use gprl_nn::{Cache, LayerSpec, Mlp};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::config::NlmConfig;
use crate::error::Result;

/// Per-column affine standardisation `z = (x − mean) / std`, fitted on training data (a column
/// with zero spread gets `std = 1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scaler {
    /// Column means.
    pub mean: Vec<f64>,
    /// Column standard deviations (population, `> 0`).
    pub std: Vec<f64>,
}

impl Scaler {
    /// Fit to `x` (`[n, d]` row-major). An empty `x` gives the identity.
    pub fn fit(x: &[f64], d: usize) -> Self {
        let n = x.len().checked_div(d).unwrap_or(0);
        let mut mean = vec![0.0; d];
        let mut std = vec![1.0; d];
        if n == 0 {
            return Self { mean, std };
        }
        for row in x.chunks_exact(d) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut var = vec![0.0; d];
        for row in x.chunks_exact(d) {
            for ((s, v), m) in var.iter_mut().zip(row).zip(&mean) {
                *s += (v - m) * (v - m);
            }
        }
        for (s, v) in std.iter_mut().zip(&var) {
            let sd = (v / n as f64).sqrt();
            *s = if sd > 1e-12 * (1.0 + sd) && sd.is_finite() {
                sd
            } else {
                1.0
            };
        }
        Self { mean, std }
    }

    /// Number of columns.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Standardise `x` (`[n, d]`) in place.
    pub fn apply(&self, x: &mut [f64]) {
        let d = self.dim();
        for row in x.chunks_exact_mut(d) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
    }
}

/// The feature network: `Mlp` over the standardised encoded input whose last layer is the last
/// hidden layer (activation included); the features are its output with a 1 appended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureNet {
    /// The network (`input_dim → hidden…`).
    pub mlp: Mlp<f64>,
}

impl FeatureNet {
    /// A freshly initialised network (PyTorch-default initialisation) for `input_dim` inputs.
    pub fn new<R: Rng + ?Sized>(input_dim: usize, cfg: &NlmConfig, rng: &mut R) -> Result<Self> {
        let specs: Vec<LayerSpec> = cfg
            .hidden
            .iter()
            .map(|&w| LayerSpec::new(w, cfg.activation))
            .collect();
        Ok(Self {
            mlp: Mlp::from_specs(input_dim, &specs, rng)?,
        })
    }

    /// Number of features `P` (hidden width + 1).
    pub fn num_features(&self) -> usize {
        self.mlp.output_dim() + 1
    }

    /// Features `phi` (`[n, P]`, resized) of the standardised inputs `x` (`[n, input_dim]`);
    /// the forward pass stays in `cache` for [`FeatureNet::backward`].
    pub fn features(
        &self,
        x: &[f64],
        n: usize,
        cache: &mut Cache<f64>,
        phi: &mut Vec<f64>,
    ) -> Result<()> {
        let h = self.mlp.output_dim();
        let p = h + 1;
        let out = self.mlp.forward(x, n, cache)?;
        phi.clear();
        phi.resize(n * p, 1.0);
        for (dst, src) in phi.chunks_exact_mut(p).zip(out.chunks_exact(h)) {
            dst[..h].copy_from_slice(src);
        }
        Ok(())
    }

    /// `∂L/∂ϑ` (into `grad`, overwritten) from `∂L/∂φ` (`[n, P]`; the bias column is dropped)
    /// through the cached forward pass. `scratch` is resized to `[n, hidden]`.
    pub fn backward(
        &self,
        cache: &mut Cache<f64>,
        grad_phi: &[f64],
        scratch: &mut Vec<f64>,
        grad: &mut [f64],
    ) -> Result<()> {
        let h = self.mlp.output_dim();
        let p = h + 1;
        scratch.clear();
        for row in grad_phi.chunks_exact(p) {
            scratch.extend_from_slice(&row[..h]);
        }
        self.mlp.backward(cache, scratch, grad)?;
        Ok(())
    }
}
