//! Posterior function samples (random Fourier features + the pathwise update of Wilson et al.
//! 2020) and the posterior mean function, as batched [`StateModel`]s.

use std::cell::RefCell;
use std::f64::consts::PI;
use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use gprl_gp::linalg::{add_sq_diff, axpy, cos_in_place, dot8, se_from_sq_dists};

use super::state::{check_state_model_args, GpFit};

/// A random-Fourier-feature prior draw of one output: `Σ_i amp_i cos(ω_iᵀ (x/ℓ) + b_i)`.
#[derive(Clone, Debug)]
struct Rff {
    /// `[D, F]`: column `i` is `ω_i ~ N(0, I)` (applied to lengthscale-scaled inputs), stored by
    /// input dimension so that all features' arguments build up with one pass per dimension.
    omega_t: Vec<f64>,
    /// `[F]`, `b_i ~ U(0, 2π)`.
    phase: Vec<f64>,
    /// `[F]`, `√(2 s² / F) w_i`, `w_i ~ N(0, 1)`.
    amp: Vec<f64>,
}

impl Rff {
    fn draw(dim: usize, features: usize, signal_var: f64, rng: &mut ChaCha8Rng) -> Self {
        // drawn feature by feature ([F, D]), as before the transposed layout
        let omega: Vec<f64> = (0..features * dim)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let mut omega_t = vec![0.0; features * dim];
        for i in 0..features {
            for j in 0..dim {
                omega_t[j * features + i] = omega[i * dim + j];
            }
        }
        let phase = (0..features)
            .map(|_| rng.random::<f64>() * 2.0 * PI)
            .collect();
        let scale = (2.0 * signal_var / features as f64).sqrt();
        let amp = (0..features)
            .map(|_| scale * rng.sample::<f64, _>(StandardNormal))
            .collect();
        Self {
            omega_t,
            phase,
            amp,
        }
    }

    /// The draw at one scaled input, with `t` (`[F]`) as scratch.
    #[inline]
    fn eval(&self, zl: &[f64], t: &mut Vec<f64>) -> f64 {
        let f = self.phase.len();
        t.clear();
        t.extend_from_slice(&self.phase);
        for (w, q) in self.omega_t.chunks_exact(f).zip(zl) {
            axpy(t, *q, w);
        }
        cos_in_place(t);
        dot8(t, &self.amp)
    }
}

/// `r_j = k(zl, x_j)` for the `n` data points `xt` (`[D, N]`, by dimension) of one output's
/// squared-exponential kernel (the predictive mean and the samples share it, so that the mean
/// model and `predict`'s mean are the same numbers).
#[inline]
pub(super) fn kernel_column(zl: &[f64], xt: &[f64], n: usize, signal_var: f64, r: &mut Vec<f64>) {
    r.clear();
    r.resize(n, 0.0);
    for (col, z) in xt.chunks_exact(n.max(1)).zip(zl) {
        add_sq_diff(r, col, *z);
    }
    se_from_sq_dists(r, signal_var);
}

/// `Σ_j w_j k(zl, x_j)` ([`kernel_column`] weighted), with `r` (`[N]`) as scratch.
#[inline]
fn kernel_sum(zl: &[f64], xt: &[f64], w: &[f64], signal_var: f64, r: &mut Vec<f64>) -> f64 {
    kernel_column(zl, xt, w.len(), signal_var, r);
    dot8(r, w)
}

/// `[N, D]` row-major data as `[D, N]`.
pub(super) fn by_dimension(xl: &[f64], d: usize) -> Vec<f64> {
    let n = xl.len() / d.max(1);
    let mut t = vec![0.0; xl.len()];
    for (j, row) in xl.chunks_exact(d.max(1)).enumerate() {
        for (k, v) in row.iter().enumerate() {
            t[k * n + j] = *v;
        }
    }
    t
}

/// `f_o(x) = prior_o(x) + Σ_j weights_o[j] k_o(x, x_j)` for every output `o`, on standardised
/// targets: the posterior mean (`prior = None`, `weights = α`) or one pathwise sample.
pub(super) struct GpFunction {
    fit: Arc<GpFit>,
    prior: Vec<Option<Rff>>,
    weights: Vec<Vec<f64>>,
    /// Each output's scaled data by dimension (`[D, N]`).
    data_t: Vec<Vec<f64>>,
}

/// Buffers reused across calls: the encoded input and its lengthscale-scaled copy (`2 D`), the
/// features' arguments (`F`) and the kernel values at the data (`N`).
#[derive(Default)]
struct Scratch {
    x: Vec<f64>,
    t: Vec<f64>,
    r: Vec<f64>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl GpFunction {
    /// The posterior mean function.
    pub(super) fn mean(fit: &Arc<GpFit>) -> Self {
        Self {
            fit: Arc::clone(fit),
            prior: vec![None; fit.outputs.len()],
            weights: fit.outputs.iter().map(|g| g.alpha.clone()).collect(),
            data_t: data_by_dimension(fit),
        }
    }

    /// One posterior sample with `features` random Fourier features per output:
    /// `v = (K + σ² I)⁻¹ (y − f̃(X) − ε)`.
    pub(super) fn sample(fit: &Arc<GpFit>, features: usize, rng: &mut ChaCha8Rng) -> Self {
        let d = fit.dim;
        let mut prior = Vec::with_capacity(fit.outputs.len());
        let mut weights = Vec::with_capacity(fit.outputs.len());
        for g in &fit.outputs {
            let rff = Rff::draw(d, features, g.signal_var, rng);
            let sd = g.noise_var.sqrt();
            let mut t = Vec::with_capacity(features);
            let r: Vec<f64> = g
                .xl
                .chunks_exact(d)
                .zip(&g.y)
                .map(|(xl, y)| y - rff.eval(xl, &mut t) - sd * rng.sample::<f64, _>(StandardNormal))
                .collect();
            weights.push(g.chol.solve_vec(&r));
            prior.push(Some(rff));
        }
        Self {
            fit: Arc::clone(fit),
            prior,
            weights,
            data_t: data_by_dimension(fit),
        }
    }
}

fn data_by_dimension(fit: &GpFit) -> Vec<Vec<f64>> {
    fit.outputs
        .iter()
        .map(|g| by_dimension(&g.xl, fit.dim))
        .collect()
}

impl StateModel for GpFunction {
    fn state_dim(&self) -> usize {
        self.fit.encoding.state_dim
    }

    fn action_dim(&self) -> usize {
        self.fit.encoding.action_dim
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        _rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        let f = &*self.fit;
        let (ds, da, d) = (f.encoding.state_dim, f.encoding.action_dim, f.dim);
        let k = check_state_model_args(ds, da, states, actions, next)?;
        SCRATCH.with(|buf| {
            let buf = &mut *buf.borrow_mut();
            buf.x.resize(2 * d, 0.0);
            let (x, zl) = buf.x.split_at_mut(d);
            for c in 0..k {
                let s = &states[c * ds..(c + 1) * ds];
                f.encoding.encode(s, &actions[c * da..(c + 1) * da], x);
                f.x_scale.apply(x);
                for (o, g) in f.outputs.iter().enumerate() {
                    for ((z, v), l) in zl.iter_mut().zip(x.iter()).zip(&g.lengthscales) {
                        *z = v / l;
                    }
                    let prior = self.prior[o]
                        .as_ref()
                        .map_or(0.0, |p| p.eval(zl, &mut buf.t));
                    let out = prior
                        + kernel_sum(
                            zl,
                            &self.data_t[o],
                            &self.weights[o],
                            g.signal_var,
                            &mut buf.r,
                        );
                    next[c * ds + o] = s[o] + f.y_scale.mean[o] + f.y_scale.std[o] * out;
                }
            }
        });
        Ok(())
    }
}
