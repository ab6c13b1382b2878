//! Adam (Kingma & Ba 2015, "Adam: A method for stochastic optimization") with
//! `torch.optim.Adam` semantics, gradient-norm clipping (`torch.nn.utils.clip_grad_norm_`, as
//! Stable-Baselines3 applies with `max_grad_norm`) and Polyak averaging of target networks.

use crate::error::check_len;
use crate::{Float, Result};

/// Adam as `torch.optim.Adam` (β = (0.9, 0.999), ε = 1e-8, no weight decay, no AMSGrad).
///
/// The update is PyTorch's formulation `p −= lr/bc1 · m / (√v/√bc2 + ε)`, with the moment
/// arithmetic in the same order, so an `f32` Adam reproduces the earlier `gprl_rl::nn::Adam`
/// bit for bit. Serialised as `{lr, beta1, beta2, eps, t, m, v}`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "T: Float")]
pub struct Adam<T: Float = f32> {
    /// Step size.
    pub lr: T,
    /// β1 (first-moment decay).
    pub beta1: T,
    /// β2 (second-moment decay).
    pub beta2: T,
    /// ε.
    pub eps: T,
    t: u64,
    m: Vec<T>,
    v: Vec<T>,
}

impl<T: Float> Adam<T> {
    /// Fresh state for `n` parameters with PyTorch's defaults.
    pub fn new(n: usize, lr: T) -> Self {
        Self {
            lr,
            beta1: T::from_f64(0.9),
            beta2: T::from_f64(0.999),
            eps: T::from_f64(1e-8),
            t: 0,
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
        }
    }

    /// Number of parameters this state is for.
    pub fn len(&self) -> usize {
        self.m.len()
    }

    /// Whether the state is for zero parameters.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One step. Moments below 1e-30 are flushed to zero: moments of parameters whose gradient
    /// is always zero (dead ReLU units) otherwise decay into `f32` subnormals, which made this
    /// loop ~50x slower. `Err` if `params` or `grad` do not have [`len`](Self::len) entries.
    pub fn step(&mut self, params: &mut [T], grad: &[T]) -> Result<()> {
        check_len("adam params", self.m.len(), params.len())?;
        check_len("adam grad", self.m.len(), grad.len())?;
        self.t += 1;
        let one = T::ONE;
        let bc1 = one - self.beta1.powi(self.t as i32);
        let bc2 = one - self.beta2.powi(self.t as i32);
        let k = Consts {
            step: self.lr / bc1,
            bc2s: bc2.sqrt(),
            b1: self.beta1,
            b2: self.beta2,
            eps: self.eps,
        };
        update(params, grad, &mut self.m, &mut self.v, &k);
        Ok(())
    }
}

/// The per-step constants of [`Adam::step`].
struct Consts<T> {
    step: T,
    bc2s: T,
    b1: T,
    b2: T,
    eps: T,
}

/// The elementwise update, compiled for AVX2 when the CPU has it (chosen at run time,
/// [`crate::float`]'s `dispatch_wide`): the same IEEE operations in the same order as the
/// baseline build, so every variant computes the same bits, only wider.
fn update<T: Float>(params: &mut [T], grad: &[T], m: &mut [T], v: &mut [T], k: &Consts<T>) {
    #[inline(always)]
    fn body<T: Float>(params: &mut [T], grad: &[T], m: &mut [T], v: &mut [T], k: &Consts<T>) {
        let one = T::ONE;
        let tiny = T::from_f64(1e-30);
        let (b1, b2) = (k.b1, k.b2);
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(m.iter_mut())
            .zip(v.iter_mut())
        {
            let g = *g;
            let mm = b1 * *m + (one - b1) * g;
            let vv = b2 * *v + (one - b2) * g * g;
            *m = if mm.abs() < tiny { T::ZERO } else { mm };
            *v = if vv < tiny { T::ZERO } else { vv };
            *p -= k.step * *m / (v.sqrt() / k.bc2s + k.eps);
        }
    }
    crate::float::dispatch_wide!(body::<T>(params, grad, m, v, k)
        with (params: &mut [T], grad: &[T], m: &mut [T], v: &mut [T], k: &Consts<T>))
}

/// Polyak averaging `target ← (1 − τ) target + τ online` (target networks of SAC, TD3, CSIL;
/// SB3's `polyak_update`: `mul_(1 − τ)` then `add(·, alpha = τ)`), elementwise.
pub fn polyak_update<T: Float>(target: &mut [T], online: &[T], tau: T) -> Result<()> {
    check_len("polyak online", target.len(), online.len())?;
    #[inline(always)]
    fn body<T: Float>(target: &mut [T], online: &[T], tau: T) {
        let keep = T::ONE - tau;
        for (t, o) in target.iter_mut().zip(online) {
            *t = *t * keep + tau * *o;
        }
    }
    crate::float::dispatch_wide!(body::<T>(target, online, tau)
        with (target: &mut [T], online: &[T], tau: T));
    Ok(())
}

/// `torch.nn.utils.clip_grad_norm_`: scale `grad` so its L2 norm is at most `max_norm`
/// (coefficient `max_norm / (norm + 1e-6)`, applied only when < 1; the norm is accumulated in
/// `f64`). Returns the norm before clipping.
pub fn clip_grad_norm<T: Float>(grad: &mut [T], max_norm: T) -> T {
    let norm = T::from_f64(
        grad.iter()
            .map(|g| g.to_f64() * g.to_f64())
            .sum::<f64>()
            .sqrt(),
    );
    let coef = max_norm / (norm + T::from_f64(1e-6));
    if coef < T::ONE {
        grad.iter_mut().for_each(|g| *g *= coef);
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The f64-spelled constants round to the f32 literals the original code used.
    #[test]
    fn f32_constants_round_to_the_literals() {
        assert_eq!(f32::from_f64(0.9), 0.9f32);
        assert_eq!(f32::from_f64(0.999), 0.999f32);
        assert_eq!(f32::from_f64(1e-8), 1e-8f32);
        assert_eq!(f32::from_f64(1e-30), 1e-30f32);
        assert_eq!(f32::from_f64(1e-6), 1e-6f32);
        assert_eq!(f32::from_f64(0.5), 0.5f32);
    }

    #[test]
    fn clip_and_shape_errors() {
        let mut gg = vec![30.0f32, 40.0];
        let n = clip_grad_norm(&mut gg, 10.0);
        assert!((n - 50.0).abs() < 1e-4);
        assert!((gg[0] - 6.0).abs() < 1e-4 && (gg[1] - 8.0).abs() < 1e-4);
        let mut small = vec![0.3f64, 0.4];
        assert!((clip_grad_norm(&mut small, 10.0) - 0.5).abs() < 1e-12);
        assert_eq!(small, vec![0.3, 0.4]);
        let mut a = Adam::new(2, 1e-3f64);
        assert!(a.step(&mut [0.0; 3], &[0.0; 2]).is_err());
        assert!(a.step(&mut [0.0; 2], &[0.0; 1]).is_err());
        assert_eq!(a.steps(), 0);
    }

    #[test]
    fn polyak_moves_the_target_by_tau() {
        let mut t = vec![1.0f32; 37];
        let o: Vec<f32> = (0..37).map(|i| i as f32).collect();
        polyak_update(&mut t, &o, 0.25).unwrap();
        for (i, v) in t.iter().enumerate() {
            assert_eq!(*v, 1.0 * 0.75 + 0.25 * i as f32);
        }
        assert!(polyak_update(&mut t, &o[1..], 0.25).is_err());
    }

    /// First step of Adam moves every parameter by lr · sign(g) (bias correction).
    #[test]
    fn first_step_is_lr_times_sign() {
        let mut a = Adam::new(3, 0.01f64);
        let mut p = vec![1.0, 2.0, 3.0];
        a.step(&mut p, &[0.5, -2.0, 1e-3]).unwrap();
        for (p, want) in p.iter().zip([0.99, 2.01, 2.99]) {
            assert!((p - want).abs() < 1e-6, "{p} vs {want}");
        }
    }
}
