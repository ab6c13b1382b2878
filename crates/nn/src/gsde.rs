//! Generalized state-dependent exploration, gSDE (Raffin, Kober & Stulp 2021, "Smooth
//! exploration for robotic reinforcement learning"), tanh-squashed, as Stable-Baselines3's
//! `StateDependentNoiseDistribution` computes it for SAC (`common/distributions.py` with
//! `full_std=True`, `use_expln=False`, `learn_features=True`, `squash_output=True`; the mean
//! clip is the actor's `clip_mean` Hardtanh, `sac/policies.py`).
//!
//! The parts, by name:
//!
//! * **log-std matrix** `L` (`[k, d]`, `k` = the width of the policy's last hidden layer, the
//!   *latent features* `z`; a trainable parameter initialised at `log_std_init`), `σ = e^L`;
//! * **noise matrix** `W = σ ⊙ E`, `E ~ N(0, 1)^{k×d}` drawn by the caller
//!   ([`StateDependentNoise::exploration_matrix`]); SB3 redraws it at the start of every rollout,
//!   every `sde_sample_freq` env steps within one if that is > 0, and before every gradient step;
//! * the **exploration noise** is state dependent: `z(s) W`, so the behaviour is a smooth
//!   function of the state between redraws; the action is `a = tanh(m + z W)`, `m =
//!   clamp(μ, −c, c)` the clipped mean (`clip_mean` c = 2);
//! * the **distribution** the log-likelihood uses: per action dimension `j`, a Gaussian with
//!   mean `m_j` and variance `s_j² = Σ_k z_k² σ_kj² + ϵ` (`ϵ = 1e-6`), evaluated at `g =
//!   atanh(clamp(a, −1 + eps, 1 − eps))` (the float type's machine epsilon, SB3's
//!   `TanhBijector.inverse`), minus the squash correction `Σ_j ln(1 − tanh(g)² + ϵ)`.
//!
//! Gradients flow into the mean, into the latent features (`learn_features=True`) and into `L`
//! both through the variance and through the reparameterised noise matrix `W = e^L ⊙ E`
//! ([`StateDependentNoise::sample_backward`]).

use crate::error::check_len;
use crate::tanh_gaussian::HALF_LN_2PI;
use crate::{Float, NnError, Result};

/// gSDE's constants (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StateDependentNoise {
    /// `ϵ` added to the variance and inside the squash correction (SB3 1e-6).
    pub epsilon: f64,
    /// The mean is clipped to `[−mean_clip, mean_clip]` (SB3's `clip_mean` = 2; 0 = no clip).
    pub mean_clip: f64,
}

impl Default for StateDependentNoise {
    fn default() -> Self {
        Self::SB3
    }
}

/// The buffers of one draw ([`StateDependentNoise::sample`]), kept for the reverse pass.
#[derive(Clone, Debug, Default)]
pub struct SdeSample<T: Float = f32> {
    batch: usize,
    latent_dim: usize,
    dim: usize,
    /// Actions (`[batch, dim]`).
    pub actions: Vec<T>,
    /// `log π(a)` per row (`[batch]`).
    pub log_prob: Vec<T>,
    latent: Vec<T>,
    mean: Vec<T>,
    mean_inside: Vec<bool>,
    w: Vec<T>,
    std2: Vec<T>,
    g: Vec<T>,
    dg_dx: Vec<T>,
    scale: Vec<T>,
}

impl<T: Float> SdeSample<T> {
    /// Rows of the last draw.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

impl StateDependentNoise {
    /// Stable-Baselines3's constants (`ϵ` = 1e-6, mean clip 2).
    pub const SB3: StateDependentNoise = StateDependentNoise {
        epsilon: 1e-6,
        mean_clip: 2.0,
    };

    /// `Err` unless both constants are finite and ≥ 0.
    pub fn validate(&self) -> Result<()> {
        for (what, v) in [
            ("gSDE epsilon", self.epsilon),
            ("gSDE mean clip", self.mean_clip),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(NnError::Invalid {
                    what,
                    why: format!("{v} must be finite and >= 0"),
                });
            }
        }
        Ok(())
    }

    /// The noise matrix `W = e^L ⊙ E` (`[k, d]`) for standard-normal `noise` `E`.
    pub fn exploration_matrix<T: Float>(log_std: &[T], noise: &[T], out: &mut [T]) -> Result<()> {
        check_len("gSDE noise", log_std.len(), noise.len())?;
        check_len("gSDE matrix", log_std.len(), out.len())?;
        for ((o, l), e) in out.iter_mut().zip(log_std).zip(noise) {
            *o = *e * l.exp();
        }
        Ok(())
    }

    fn clip<T: Float>(&self, x: T) -> T {
        if self.mean_clip > 0.0 {
            let c = T::from_f64(self.mean_clip);
            x.max(-c).min(c)
        } else {
            x
        }
    }

    /// The deterministic action `tanh(clip(μ))` (evaluation), written into `out`.
    pub fn mode<T: Float>(&self, mean: &[T], out: &mut [T]) -> Result<()> {
        check_len("mode out", mean.len(), out.len())?;
        for (o, m) in out.iter_mut().zip(mean) {
            *o = self.clip(*m).tanh();
        }
        Ok(())
    }

    /// Behaviour actions `tanh(clip(μ) + z W)` for latent rows `z` (`[batch, k]`), raw means
    /// (`[batch, dim]`) and a noise matrix `w` (`[k, dim]`), written into `out` (`[batch, dim]`).
    pub fn act<T: Float>(
        &self,
        latent: &[T],
        mean: &[T],
        w: &[T],
        dim: usize,
        out: &mut [T],
    ) -> Result<()> {
        let (batch, k, d) = Self::shape(latent, mean, w.len(), dim)?;
        check_len("act out", batch * d, out.len())?;
        for b in 0..batch {
            for j in 0..d {
                let mut n = T::ZERO;
                for kk in 0..k {
                    n += latent[b * k + kk] * w[kk * d + j];
                }
                out[b * d + j] = (self.clip(mean[b * d + j]) + n).tanh();
            }
        }
        Ok(())
    }

    /// `(batch, k, d)` from the lengths of `latent` (`[batch, k]`), `mean` (`[batch, d]`) and a
    /// `[k, d]` matrix of `kd` entries.
    fn shape<T: Float>(
        latent: &[T],
        mean: &[T],
        kd: usize,
        d: usize,
    ) -> Result<(usize, usize, usize)> {
        let bad = || NnError::Invalid {
            what: "gSDE shapes",
            why: format!(
                "latent {}, mean {}, matrix {kd} entries are not [B, k], [B, {d}], [k, {d}]",
                latent.len(),
                mean.len()
            ),
        };
        if d == 0 || mean.is_empty() || mean.len() % d != 0 || kd % d != 0 || kd == 0 {
            return Err(bad());
        }
        let (batch, k) = (mean.len() / d, kd / d);
        if latent.len() != batch * k {
            return Err(bad());
        }
        Ok((batch, k, d))
    }

    /// A reparameterised draw for the whole batch with one noise matrix (SB3's training step:
    /// `reset_noise()` then `action_log_prob`): latent rows `z` (`[batch, k]`), raw means
    /// (`[batch, dim]`), the log-std matrix `L` and standard-normal `E` (both `[k, dim]`).
    pub fn sample<T: Float>(
        &self,
        latent: &[T],
        mean: &[T],
        log_std: &[T],
        noise: &[T],
        dim: usize,
        out: &mut SdeSample<T>,
    ) -> Result<()> {
        check_len("gSDE noise", log_std.len(), noise.len())?;
        let (batch, k, d) = Self::shape(latent, mean, log_std.len(), dim)?;
        let eps = T::from_f64(self.epsilon);
        let c = T::from_f64(HALF_LN_2PI);
        let two = T::from_f64(2.0);
        let half = T::from_f64(0.5);
        let edge = T::ONE - T::EPSILON;
        out.batch = batch;
        out.latent_dim = k;
        out.dim = d;
        out.latent.clear();
        out.latent.extend_from_slice(latent);
        out.w.clear();
        out.std2.clear();
        for (l, e) in log_std.iter().zip(noise) {
            let std = l.exp();
            out.w.push(*e * std);
            out.std2.push(std * std);
        }
        out.mean.clear();
        out.mean_inside.clear();
        let cl = T::from_f64(self.mean_clip);
        for m in mean {
            out.mean.push(self.clip(*m));
            out.mean_inside
                .push(self.mean_clip <= 0.0 || (*m > -cl && *m < cl));
        }
        out.actions.clear();
        out.log_prob.clear();
        out.g.clear();
        out.dg_dx.clear();
        out.scale.clear();
        for b in 0..batch {
            let z = &latent[b * k..(b + 1) * k];
            let mut lp = T::ZERO;
            let mut corr = T::ZERO;
            for j in 0..d {
                let (mut var, mut n) = (T::ZERO, T::ZERO);
                for (kk, zk) in z.iter().enumerate() {
                    var += *zk * *zk * out.std2[kk * d + j];
                    n += *zk * out.w[kk * d + j];
                }
                let m = out.mean[b * d + j];
                let s = (var + eps).sqrt();
                let a = (m + n).tanh();
                let inside = a >= -edge && a <= edge;
                let ac = a.max(-edge).min(edge);
                let g = half * (ac.ln_1p() - (-ac).ln_1p());
                let r = g - m;
                lp += -(r * r) / (two * (s * s)) - s.ln() - c;
                let t = g.tanh();
                corr += (T::ONE - t * t + eps).ln();
                out.actions.push(a);
                out.g.push(g);
                out.scale.push(s);
                out.dg_dx.push(if inside {
                    (half / (T::ONE + ac) + half / (T::ONE - ac)) * (T::ONE - a * a)
                } else {
                    T::ZERO
                });
            }
            out.log_prob.push(lp - corr);
        }
        Ok(())
    }

    /// Reverse pass of [`sample`](Self::sample): from `∂L/∂a` (`[batch, d]`) and `∂L/∂log π`
    /// (`[batch]`), write `∂L/∂z` (`[batch, k]`), `∂L/∂μ` (raw mean, `[batch, d]`) and `∂L/∂L`
    /// (`[k, d]`), all overwritten.
    pub fn sample_backward<T: Float>(
        &self,
        s: &SdeSample<T>,
        d_action: &[T],
        d_log_prob: &[T],
        d_latent: &mut [T],
        d_mean: &mut [T],
        d_log_std: &mut [T],
    ) -> Result<()> {
        let (batch, k, d) = (s.batch, s.latent_dim, s.dim);
        if s.actions.len() != batch * d || s.w.len() != k * d || s.latent.len() != batch * k {
            return Err(NnError::NoForward);
        }
        check_len("d_action", batch * d, d_action.len())?;
        check_len("d_log_prob", batch, d_log_prob.len())?;
        check_len("d_latent", batch * k, d_latent.len())?;
        check_len("d_mean", batch * d, d_mean.len())?;
        check_len("d_log_std", k * d, d_log_std.len())?;
        let eps = T::from_f64(self.epsilon);
        let two = T::from_f64(2.0);
        // W̄ and (σ²)̄, accumulated over the batch.
        let mut w_bar = vec![T::ZERO; k * d];
        let mut s2_bar = vec![T::ZERO; k * d];
        let mut x_bar = vec![T::ZERO; d];
        let mut v_bar = vec![T::ZERO; d];
        for b in 0..batch {
            let pb = d_log_prob[b];
            for j in 0..d {
                let i = b * d + j;
                let (a, g, m, sc) = (s.actions[i], s.g[i], s.mean[i], s.scale[i]);
                let r = g - m;
                let s2 = sc * sc;
                let t = g.tanh();
                let one_t = T::ONE - t * t;
                let g_bar = pb * (-r / s2 + two * t * one_t / (one_t + eps));
                let xb = d_action[i] * (T::ONE - a * a) + g_bar * s.dg_dx[i];
                let mb = xb + pb * r / s2;
                d_mean[i] = if s.mean_inside[i] { mb } else { T::ZERO };
                let sb = pb * (r * r / (s2 * sc) - T::ONE / sc);
                x_bar[j] = xb;
                v_bar[j] = sb / (two * sc);
            }
            let z = &s.latent[b * k..(b + 1) * k];
            let dz = &mut d_latent[b * k..(b + 1) * k];
            for (kk, (zk, dzk)) in z.iter().zip(dz.iter_mut()).enumerate() {
                let mut acc = T::ZERO;
                for j in 0..d {
                    let kj = kk * d + j;
                    acc += x_bar[j] * s.w[kj] + two * *zk * v_bar[j] * s.std2[kj];
                    w_bar[kj] += *zk * x_bar[j];
                    s2_bar[kj] += *zk * *zk * v_bar[j];
                }
                *dzk = acc;
            }
        }
        for kj in 0..k * d {
            d_log_std[kj] = w_bar[kj] * s.w[kj] + two * s2_bar[kj] * s.std2[kj];
        }
        Ok(())
    }
}
