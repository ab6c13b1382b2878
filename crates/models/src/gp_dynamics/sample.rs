//! Posterior function samples (random Fourier features + the pathwise update of Wilson et al.
//! 2020) and the posterior mean function, as batched [`StateModel`]s.

use std::cell::RefCell;
use std::f64::consts::PI;
use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::fit::se;
use super::state::{check_state_model_args, GpFit};

/// A random-Fourier-feature prior draw of one output: `Σ_i amp_i cos(ω_iᵀ (x/ℓ) + b_i)`.
#[derive(Clone, Debug)]
struct Rff {
    /// `[F, D]`, `ω_i ~ N(0, I)` (applied to lengthscale-scaled inputs).
    omega: Vec<f64>,
    /// `[F]`, `b_i ~ U(0, 2π)`.
    phase: Vec<f64>,
    /// `[F]`, `√(2 s² / F) w_i`, `w_i ~ N(0, 1)`.
    amp: Vec<f64>,
}

impl Rff {
    fn draw(dim: usize, features: usize, signal_var: f64, rng: &mut ChaCha8Rng) -> Self {
        let omega = (0..features * dim)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let phase = (0..features)
            .map(|_| rng.random::<f64>() * 2.0 * PI)
            .collect();
        let scale = (2.0 * signal_var / features as f64).sqrt();
        let amp = (0..features)
            .map(|_| scale * rng.sample::<f64, _>(StandardNormal))
            .collect();
        Self { omega, phase, amp }
    }

    #[inline]
    fn eval(&self, zl: &[f64]) -> f64 {
        let d = zl.len();
        let mut out = 0.0;
        for ((w, b), a) in self.omega.chunks_exact(d).zip(&self.phase).zip(&self.amp) {
            let mut t = *b;
            for (p, q) in w.iter().zip(zl) {
                t += p * q;
            }
            out += a * t.cos();
        }
        out
    }
}

/// `f_o(x) = prior_o(x) + Σ_j weights_o[j] k_o(x, x_j)` for every output `o`, on standardised
/// targets: the posterior mean (`prior = None`, `weights = α`) or one pathwise sample.
pub(super) struct GpFunction {
    fit: Arc<GpFit>,
    prior: Vec<Option<Rff>>,
    weights: Vec<Vec<f64>>,
}

thread_local! {
    /// Encoded input and its lengthscale-scaled copy (`2 D`), reused across calls.
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

impl GpFunction {
    /// The posterior mean function.
    pub(super) fn mean(fit: &Arc<GpFit>) -> Self {
        Self {
            fit: Arc::clone(fit),
            prior: vec![None; fit.outputs.len()],
            weights: fit.outputs.iter().map(|g| g.alpha.clone()).collect(),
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
            let r: Vec<f64> =
                g.xl.chunks_exact(d)
                    .zip(&g.y)
                    .map(|(xl, y)| y - rff.eval(xl) - sd * rng.sample::<f64, _>(StandardNormal))
                    .collect();
            weights.push(g.chol.solve_vec(&r));
            prior.push(Some(rff));
        }
        Self {
            fit: Arc::clone(fit),
            prior,
            weights,
        }
    }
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
            let mut buf = buf.borrow_mut();
            buf.resize(2 * d, 0.0);
            let (x, zl) = buf.split_at_mut(d);
            for c in 0..k {
                let s = &states[c * ds..(c + 1) * ds];
                f.encoding.encode(s, &actions[c * da..(c + 1) * da], x);
                f.x_scale.apply(x);
                for (o, g) in f.outputs.iter().enumerate() {
                    for ((z, v), l) in zl.iter_mut().zip(x.iter()).zip(&g.lengthscales) {
                        *z = v / l;
                    }
                    let mut out = self.prior[o].as_ref().map_or(0.0, |p| p.eval(zl));
                    for (xj, w) in g.xl.chunks_exact(d).zip(&self.weights[o]) {
                        out += w * se(zl, xj, g.signal_var);
                    }
                    next[c * ds + o] = s[o] + f.y_scale.mean[o] + f.y_scale.std[o] * out;
                }
            }
        });
        Ok(())
    }
}
