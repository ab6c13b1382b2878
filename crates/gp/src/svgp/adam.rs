//! Adam (Kingma & Ba 2015) with PyTorch's defaults and update rule, on parameter blocks visited
//! in a fixed order (so no flat copy of the `M²/2` variational parameters is made per step).
//!
//! (Kept here for the SVGP / deep GP until `crate::optim` has its own; the update is exactly
//! `torch.optim.Adam`'s: `θ ← θ − lr · m̂ / (√v̂ + ε)` with bias-corrected moments.)

use serde::{Deserialize, Serialize};

use crate::linalg::simd::{adam_block, adam_block_kl};

/// Adam hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdamParams {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay β₁ (0.9).
    pub beta1: f64,
    /// Second-moment decay β₂ (0.999).
    pub beta2: f64,
    /// ε (1e-8).
    pub eps: f64,
}

impl AdamParams {
    /// PyTorch defaults with the given learning rate.
    pub fn with_lr(lr: f64) -> Self {
        AdamParams {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Persistent Adam state (moments and step count) for a parameter vector of fixed length.
#[derive(Debug, Clone)]
pub struct AdamState {
    /// Hyperparameters.
    pub hp: AdamParams,
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
    cursor: usize,
    c1: f64,
    c2: f64,
}

/// The per-step constants of one block update (see [`AdamState::next_block`]).
struct BlockConsts {
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: f64,
    inv_c2: f64,
}

impl AdamState {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, hp: AdamParams) -> Self {
        AdamState {
            hp,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
            cursor: 0,
            c1: 1.0,
            c2: 1.0,
        }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.m.len()
    }

    /// Whether the state is empty.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// Starts a step: increments the counter and rewinds the block cursor.
    pub fn begin(&mut self) {
        self.t += 1;
        self.cursor = 0;
        self.c1 = 1.0 - self.hp.beta1.powi(self.t as i32);
        self.c2 = 1.0 - self.hp.beta2.powi(self.t as i32);
    }

    /// The moments of the next `n` parameters (advancing the cursor past them) and this step's
    /// constants: `step = lr / (1 − β₁ᵗ)`, `inv_c2 = 1 / (1 − β₂ᵗ)`.
    fn next_block(&mut self, n: usize) -> (&mut [f64], &mut [f64], BlockConsts) {
        let o = self.cursor;
        self.cursor += n;
        let b = BlockConsts {
            beta1: self.hp.beta1,
            beta2: self.hp.beta2,
            eps: self.hp.eps,
            step: self.hp.lr / self.c1,
            inv_c2: 1.0 / self.c2,
        };
        (&mut self.m[o..o + n], &mut self.v[o..o + n], b)
    }

    /// Updates the next block `p` with its gradient of the *minimised* objective `g`.
    pub fn update_block(&mut self, p: &mut [f64], g: &[f64]) {
        let (m, v, b) = self.next_block(p.len());
        adam_block(p, g, m, v, 1.0, b.beta1, b.beta2, b.step, b.inv_c2, b.eps);
    }

    /// [`AdamState::ascend_block`] for one column `p = S[j.., j]` of a variational square root,
    /// its data gradient `g` and the KL term `kl_scale · ∂KL/∂S` added on the fly, exactly as
    /// `SvgpUnit::kl_backward(kl_scale, ·)` followed by `ascend_block` would (same operations,
    /// same bits): `g_i + kl_scale · p_i`, minus `kl_scale / p_0` on the diagonal `p_0`.
    pub fn ascend_block_kl(&mut self, p: &mut [f64], g: &[f64], kl_scale: f64) {
        let (m, v, b) = self.next_block(p.len());
        adam_block_kl(
            p, g, m, v, kl_scale, b.beta1, b.beta2, b.step, b.inv_c2, b.eps,
        );
    }

    /// Skips a block of `n` parameters that is held fixed (its moments stay untouched).
    pub fn skip_block(&mut self, n: usize) {
        self.cursor += n;
    }

    /// Updates a block whose gradient is that of a *maximised* objective (e.g. the ELBO).
    pub fn ascend_block(&mut self, p: &mut [f64], g: &[f64]) {
        let (m, v, b) = self.next_block(p.len());
        adam_block(p, g, m, v, -1.0, b.beta1, b.beta2, b.step, b.inv_c2, b.eps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_minimises_a_quadratic_like_torch() {
        // torch.optim.Adam([x], lr=0.1) on f = (x - 3)^2 from x = 0: after one step x = 0.1
        let mut st = AdamState::new(1, AdamParams::with_lr(0.1));
        let mut x = [0.0];
        st.begin();
        let g = [2.0 * (x[0] - 3.0)];
        st.update_block(&mut x, &g);
        assert!((x[0] - 0.1).abs() < 1e-9);
        for _ in 0..2000 {
            st.begin();
            let g = [2.0 * (x[0] - 3.0)];
            st.update_block(&mut x, &g);
        }
        assert!((x[0] - 3.0).abs() < 1e-3);
    }
}
