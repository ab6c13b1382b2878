//! Prediction: the fitted feature map with its scalers ([`Predictor`]), a pool of reusable
//! buffers so batched predictions do not allocate after warm-up, and the predictive moments.

use std::sync::{Mutex, PoisonError};

use gprl_nn::Cache;

use super::features::{FeatureNet, Scaler};
use super::objective::Posterior;
use crate::data::{check_finite, check_len, Encoding};
use crate::error::Result;

/// Buffers of one batched prediction.
#[derive(Default)]
pub(crate) struct Scratch {
    x: Vec<f64>,
    pub(crate) phi: Vec<f64>,
    pub(crate) u: Vec<f64>,
    cache: Cache<f64>,
}

/// The fitted feature map: encoding, input scaler, network, target scaler. Shared (behind an
/// `Arc`) by the model, its mean model and its samples.
pub struct Predictor {
    pub(crate) encoding: Encoding,
    pub(crate) x_scaler: Scaler,
    pub(crate) y_scaler: Scaler,
    pub(crate) net: FeatureNet,
    pool: Mutex<Vec<Scratch>>,
}

impl Clone for Predictor {
    fn clone(&self) -> Self {
        Self::new(
            self.encoding.clone(),
            self.x_scaler.clone(),
            self.y_scaler.clone(),
            self.net.clone(),
        )
    }
}

impl std::fmt::Debug for Predictor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Predictor")
            .field("encoding", &self.encoding)
            .field("features", &self.net.num_features())
            .finish()
    }
}

impl Predictor {
    pub(crate) fn new(
        encoding: Encoding,
        x_scaler: Scaler,
        y_scaler: Scaler,
        net: FeatureNet,
    ) -> Self {
        Self {
            encoding,
            x_scaler,
            y_scaler,
            net,
            pool: Mutex::new(Vec::new()),
        }
    }

    /// Number of features `P`.
    pub fn num_features(&self) -> usize {
        self.net.num_features()
    }

    /// The target scaler (`Δ` mean and std per state entry).
    pub fn target_scaler(&self) -> &Scaler {
        &self.y_scaler
    }

    /// Check a batch, returning `K`.
    pub(crate) fn check_batch(&self, states: &[f64], actions: &[f64]) -> Result<usize> {
        let (ds, da) = (self.encoding.state_dim, self.encoding.action_dim);
        let k = states.len() / ds.max(1);
        check_len("states [K, d_s]", k * ds, states.len())?;
        check_len("actions [K, d_a]", k * da, actions.len())?;
        check_finite("states", states)?;
        check_finite("actions", actions)?;
        Ok(k)
    }

    /// Run `f` on the features (`[K, P]`, standardised inputs) of a raw batch, with a scratch
    /// vector; the buffers come from (and go back to) the pool.
    pub(crate) fn with_features<R>(
        &self,
        states: &[f64],
        actions: &[f64],
        f: impl FnOnce(usize, &[f64], &mut Vec<f64>) -> R,
    ) -> Result<R> {
        let k = self.check_batch(states, actions)?;
        let mut s = self
            .pool
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .pop()
            .unwrap_or_default();
        let r = self.features_into(states, actions, k, &mut s);
        let out = r.map(|_| f(k, &s.phi, &mut s.u));
        self.pool
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(s);
        out
    }

    fn features_into(
        &self,
        states: &[f64],
        actions: &[f64],
        k: usize,
        s: &mut Scratch,
    ) -> Result<()> {
        let (ds, da, dx) = (
            self.encoding.state_dim,
            self.encoding.action_dim,
            self.encoding.input_dim(),
        );
        s.x.clear();
        s.x.resize(k * dx, 0.0);
        for i in 0..k {
            self.encoding.encode(
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
                &mut s.x[i * dx..(i + 1) * dx],
            );
        }
        self.x_scaler.apply(&mut s.x);
        self.net.features(&s.x, k, &mut s.cache, &mut s.phi)
    }

    /// Features (`[K, P]`) of a raw batch, allocated (for fitting and `d̃`).
    pub(crate) fn features_vec(&self, states: &[f64], actions: &[f64]) -> Result<Vec<f64>> {
        self.with_features(states, actions, |_, phi, _| phi.to_vec())
    }
}

/// `Δ` mean (`[K, d]`) of weights `w` (`[d, P]`, standardised) at features `phi`, in original
/// units.
pub(crate) fn delta_mean(pred: &Predictor, phi: &[f64], w: &[f64], out: &mut [f64]) {
    let p = pred.num_features();
    let d = pred.y_scaler.dim();
    for (row, o) in phi.chunks_exact(p).zip(out.chunks_exact_mut(d)) {
        for j in 0..d {
            let wj = &w[j * p..(j + 1) * p];
            let z: f64 = row.iter().zip(wj).map(|(a, b)| a * b).sum();
            o[j] = pred.y_scaler.mean[j] + pred.y_scaler.std[j] * z;
        }
    }
}

/// `Δ` mean and epistemic variance `φᵀ Σ_j φ` (both `[K, d]`, original units).
pub(crate) fn delta_moments(
    pred: &Predictor,
    post: &Posterior,
    phi: &[f64],
    u: &mut Vec<f64>,
    mean: &mut [f64],
    var: &mut [f64],
) {
    let (p, d) = (post.p, post.d);
    delta_mean(pred, phi, &post.mean, mean);
    u.clear();
    u.resize(p, 0.0);
    for (row, v) in phi.chunks_exact(p).zip(var.chunks_exact_mut(d)) {
        for (j, vj) in v.iter_mut().enumerate() {
            let s = post.factor_of(j);
            u.iter_mut().for_each(|x| *x = 0.0);
            for (i, fi) in row.iter().enumerate() {
                for (uk, sk) in u.iter_mut().zip(&s[i * p..(i + 1) * p]) {
                    *uk += fi * sk;
                }
            }
            let q: f64 = u.iter().map(|x| x * x).sum();
            let sd = pred.y_scaler.std[j];
            *vj = sd * sd * q;
        }
    }
}
