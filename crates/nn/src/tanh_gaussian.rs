//! The tanh-squashed diagonal Gaussian policy head of soft actor-critic (Haarnoja et al. 2018,
//! "Soft actor-critic: off-policy maximum entropy deep reinforcement learning with a stochastic
//! actor", appendix C), as Stable-Baselines3 computes it (`SquashedDiagGaussianDistribution`
//! with its `TanhBijector`, `common/distributions.py`; the log-std clamp of `sac/policies.py`).
//!
//! Per row and action dimension `j`, from the network's raw mean `μ` and log-std `ℓ`:
//!
//! * `ℓ ← clamp(ℓ, log_std_min, log_std_max)`, `σ = e^ℓ`;
//! * a reparameterised draw `u = μ + σ ε` (`ε ~ N(0, 1)`, supplied by the caller), the action
//!   `a = tanh(u)`;
//! * `log π(a) = Σ_j [−(u − μ)² / (2σ²) − ln σ − ½ ln 2π] − Σ_j ln(1 − a² + ϵ)` with SB3's
//!   `ϵ = 1e-6` (the change of variables through tanh; `ϵ` keeps the log finite at `|a| = 1`).
//!
//! The reverse pass ([`TanhGaussian::sample_backward`]) takes cotangents of the actions and of the
//! log-likelihoods and returns those of `μ` and of the raw `ℓ` (zero where the clamp is active,
//! as `torch.clamp`'s gradient). Because `u − μ = σ ε`, the Gaussian term's dependence on `μ`
//! and `ℓ` through `u` cancels its direct one, exactly as in PyTorch's autograd, leaving
//! `∂/∂μ = ∂/∂u` and `∂/∂ℓ = σ ε ∂/∂u − p̄`.
//!
//! [`TanhGaussian::log_prob`] is the likelihood of *given* actions (demonstrations, a behaviour
//! policy's actions): `u = atanh(clamp(a, −1 + eps, 1 − eps))` with the float type's machine
//! epsilon, SB3's `TanhBijector.inverse`, and its gradients with respect to `μ` and `ℓ`.

use crate::error::check_len;
use crate::{Float, NnError, Result};

/// `½ ln 2π` (what `torch.distributions.Normal.log_prob` subtracts as `log(sqrt(2π))`).
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// The squashed-Gaussian head's constants (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TanhGaussian {
    /// Lower clamp of the log-std (SB3 `LOG_STD_MIN` = −20).
    pub log_std_min: f64,
    /// Upper clamp of the log-std (SB3 `LOG_STD_MAX` = 2).
    pub log_std_max: f64,
    /// `ϵ` inside `ln(1 − a² + ϵ)` (SB3 1e-6).
    pub epsilon: f64,
}

impl Default for TanhGaussian {
    fn default() -> Self {
        Self::SB3
    }
}

/// The buffers of one reparameterised draw ([`TanhGaussian::sample`]), kept for the reverse pass.
#[derive(Clone, Debug, Default)]
pub struct SquashedSample<T: Float = f32> {
    batch: usize,
    dim: usize,
    /// Actions `tanh(u)` (`[batch, dim]`).
    pub actions: Vec<T>,
    /// `log π(a)` per row (`[batch]`).
    pub log_prob: Vec<T>,
    std: Vec<T>,
    noise: Vec<T>,
    /// Whether the raw log-std lay inside the clamp (its gradient passes).
    inside: Vec<bool>,
}

impl<T: Float> SquashedSample<T> {
    /// Rows of the last draw.
    pub fn batch(&self) -> usize {
        self.batch
    }
    /// Action dimension of the last draw.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

fn check_dim(dim: usize, n: usize) -> Result<usize> {
    if dim == 0 || n % dim != 0 {
        return Err(NnError::Invalid {
            what: "action dim",
            why: format!("{n} values are not rows of {dim}"),
        });
    }
    Ok(n / dim)
}

impl TanhGaussian {
    /// Stable-Baselines3's constants: clamp [−20, 2], `ϵ` = 1e-6.
    pub const SB3: TanhGaussian = TanhGaussian {
        log_std_min: -20.0,
        log_std_max: 2.0,
        epsilon: 1e-6,
    };

    /// `Err` unless `log_std_min < log_std_max` (both finite) and `ϵ ≥ 0`.
    pub fn validate(&self) -> Result<()> {
        if !(self.log_std_min.is_finite()
            && self.log_std_max.is_finite()
            && self.log_std_min < self.log_std_max)
        {
            return Err(NnError::Invalid {
                what: "log-std clamp",
                why: format!("[{}, {}]", self.log_std_min, self.log_std_max),
            });
        }
        if !(self.epsilon >= 0.0 && self.epsilon.is_finite()) {
            return Err(NnError::Invalid {
                what: "squash epsilon",
                why: format!("{} must be finite and >= 0", self.epsilon),
            });
        }
        Ok(())
    }

    /// The deterministic action `tanh(μ)` (the distribution's mode as SB3 defines it, used for
    /// evaluation), written into `out` (same length as `mean`).
    pub fn mode<T: Float>(mean: &[T], out: &mut [T]) -> Result<()> {
        check_len("mode out", mean.len(), out.len())?;
        for (o, m) in out.iter_mut().zip(mean) {
            *o = m.tanh();
        }
        Ok(())
    }

    /// A reparameterised draw for `[batch, dim]` raw means and log-stds and standard-normal
    /// `noise`; the actions and log-likelihoods land in `out` (its buffers are reused).
    pub fn sample<T: Float>(
        &self,
        mean: &[T],
        log_std: &[T],
        noise: &[T],
        dim: usize,
        out: &mut SquashedSample<T>,
    ) -> Result<()> {
        let batch = check_dim(dim, mean.len())?;
        check_len("log_std", mean.len(), log_std.len())?;
        check_len("noise", mean.len(), noise.len())?;
        let (lo, hi) = (T::from_f64(self.log_std_min), T::from_f64(self.log_std_max));
        let eps = T::from_f64(self.epsilon);
        let c = T::from_f64(HALF_LN_2PI);
        let two = T::from_f64(2.0);
        out.batch = batch;
        out.dim = dim;
        out.actions.clear();
        out.log_prob.clear();
        out.std.clear();
        out.noise.clear();
        out.inside.clear();
        out.noise.extend_from_slice(noise);
        for b in 0..batch {
            let mut lp = T::ZERO;
            let mut corr = T::ZERO;
            for j in 0..dim {
                let i = b * dim + j;
                let raw = log_std[i];
                out.inside.push(raw >= lo && raw <= hi);
                let ls = raw.max(lo).min(hi);
                let std = ls.exp();
                let u = mean[i] + noise[i] * std;
                let a = u.tanh();
                let d = u - mean[i];
                lp += -(d * d) / (two * (std * std)) - std.ln() - c;
                corr += (T::ONE - a * a + eps).ln();
                out.std.push(std);
                out.actions.push(a);
            }
            out.log_prob.push(lp - corr);
        }
        Ok(())
    }

    /// Reverse pass of [`sample`](Self::sample): from `∂L/∂a` (`[batch, dim]`) and `∂L/∂log π`
    /// (`[batch]`), write `∂L/∂μ` and `∂L/∂ℓ` (raw log-std; overwritten, `[batch, dim]`).
    pub fn sample_backward<T: Float>(
        &self,
        s: &SquashedSample<T>,
        d_action: &[T],
        d_log_prob: &[T],
        d_mean: &mut [T],
        d_log_std: &mut [T],
    ) -> Result<()> {
        let n = s.batch * s.dim;
        if s.actions.len() != n || s.std.len() != n {
            return Err(NnError::NoForward);
        }
        check_len("d_action", n, d_action.len())?;
        check_len("d_log_prob", s.batch, d_log_prob.len())?;
        check_len("d_mean", n, d_mean.len())?;
        check_len("d_log_std", n, d_log_std.len())?;
        let eps = T::from_f64(self.epsilon);
        let two = T::from_f64(2.0);
        for (b, &pb) in d_log_prob.iter().enumerate() {
            for j in 0..s.dim {
                let i = b * s.dim + j;
                let a = s.actions[i];
                let one_m = T::ONE - a * a;
                // d/du of −ln(1 − tanh(u)² + ϵ)
                let g_corr = two * a * one_m / (one_m + eps);
                let du = d_action[i] * one_m + pb * g_corr;
                d_mean[i] = du;
                d_log_std[i] = if s.inside[i] {
                    du * s.noise[i] * s.std[i] - pb
                } else {
                    T::ZERO
                };
            }
        }
        Ok(())
    }

    /// `log π(a)` of given actions `a` (`[batch, dim]`, in `[−1, 1]`) under raw means and
    /// log-stds, written into `log_prob` (`[batch]`). With `grads = Some((d_mean, d_log_std))`,
    /// also the per-element derivatives `∂ log π(a_b) / ∂μ_{b j}` and `∂ log π(a_b) / ∂ℓ_{b j}`
    /// (raw log-std; 0 where clamped), each `[batch, dim]`; multiply by a row's cotangent for a
    /// loss gradient.
    pub fn log_prob<T: Float>(
        &self,
        mean: &[T],
        log_std: &[T],
        actions: &[T],
        dim: usize,
        log_prob: &mut [T],
        grads: Option<(&mut [T], &mut [T])>,
    ) -> Result<()> {
        let batch = check_dim(dim, mean.len())?;
        check_len("log_std", mean.len(), log_std.len())?;
        check_len("actions", mean.len(), actions.len())?;
        check_len("log_prob", batch, log_prob.len())?;
        let (mut d_mean, mut d_log_std) = match grads {
            Some((m, l)) => {
                check_len("d_mean", mean.len(), m.len())?;
                check_len("d_log_std", mean.len(), l.len())?;
                (Some(m), Some(l))
            }
            None => (None, None),
        };
        let (lo, hi) = (T::from_f64(self.log_std_min), T::from_f64(self.log_std_max));
        let eps = T::from_f64(self.epsilon);
        let c = T::from_f64(HALF_LN_2PI);
        let two = T::from_f64(2.0);
        let half = T::from_f64(0.5);
        let edge = T::ONE - T::EPSILON;
        for (b, out) in log_prob.iter_mut().enumerate() {
            let mut lp = T::ZERO;
            let mut corr = T::ZERO;
            for j in 0..dim {
                let i = b * dim + j;
                let raw = log_std[i];
                let ls = raw.max(lo).min(hi);
                let std = ls.exp();
                let a = actions[i];
                let ac = a.max(-edge).min(edge);
                let u = half * (ac.ln_1p() - (-ac).ln_1p());
                let d = u - mean[i];
                let var = std * std;
                lp += -(d * d) / (two * var) - std.ln() - c;
                corr += (T::ONE - a * a + eps).ln();
                if let Some(dm) = d_mean.as_deref_mut() {
                    dm[i] = d / var;
                }
                if let Some(dl) = d_log_std.as_deref_mut() {
                    dl[i] = if raw >= lo && raw <= hi {
                        d * d / var - T::ONE
                    } else {
                        T::ZERO
                    };
                }
            }
            *out = lp - corr;
        }
        Ok(())
    }
}
