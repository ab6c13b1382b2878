//! SAC's three losses (SB3 `SAC.train`), each with its gradient, and [`SoftTerms`], the seam
//! through which an algorithm built on SAC (CSIL: a coherent reward, a KL to the behaviour-cloned
//! policy, critic regularisers, demonstration minibatches) adds its terms without a second copy
//! of the update.
//!
//! With `B` the minibatch size, `α` the entropy coefficient and `log p` an optional log prior
//! supplied by [`SoftTerms::log_prior`] (absent for SAC):
//!
//! * soft target `y = r + (1 − done) γ V(s')`, `V(s') = min_i Q̄_i(s', a') − α (log π(a'|s') −
//!   log p(a'|s'))`, `a' ~ π(·|s')` ([`soft_target`]);
//! * critic loss `½ Σ_i mean_b (Q_i(s, a) − y)²` ([`critic_loss`]);
//! * actor loss `mean_b [α (log π(ã|s) − log p(ã|s)) − min_i Q_i(s, ã)]`, `ã ~ π(·|s)`
//!   reparameterised ([`actor_loss`]);
//! * temperature loss `−log α · mean_b (log π(ã|s) + H̄)`, `H̄` the target entropy
//!   ([`entropy_coef_loss`]).

use crate::buffer::ContinuousBatch;
use crate::error::Result;
use gprl_nn::Mlp;

/// `y_b = r_b + (1 − done_b) γ f(min_q_b − α (log π_b − log p_b))` into `out`, with `f` the
/// future-value transform of [`SoftTerms::future_value`] (the identity for SAC).
#[allow(clippy::too_many_arguments)]
pub fn soft_target(
    rewards: &[f32],
    dones: &[f32],
    gamma: f32,
    next_min_q: &[f32],
    next_log_prob: &[f32],
    next_log_prior: Option<&[f32]>,
    alpha: f32,
    terms: &dyn SoftTerms,
    out: &mut Vec<f32>,
) {
    out.clear();
    for b in 0..rewards.len() {
        let lp = match next_log_prior {
            Some(p) => next_log_prob[b] - p[b],
            None => next_log_prob[b],
        };
        let v = terms.future_value(next_min_q[b] - alpha * lp);
        out.push(rewards[b] + (1.0 - dones[b]) * gamma * v);
    }
}

/// `½ Σ_i mean_b (q_i − y)²` (SB3: `0.5 · sum(F.mse_loss(q_i, y))`); writes `∂/∂q_i = (q_i −
/// y) / B` into `dq[i]`.
pub fn critic_loss(q: &[Vec<f32>], y: &[f32], dq: &mut [Vec<f32>]) -> f32 {
    let n = y.len() as f32;
    let mut total = 0.0f32;
    for (qi, dqi) in q.iter().zip(dq.iter_mut()) {
        dqi.clear();
        let mut s = 0.0f32;
        for (a, t) in qi.iter().zip(y) {
            let d = *a - *t;
            s += d * d;
            dqi.push(d / n);
        }
        total += s / n;
    }
    0.5 * total
}

/// `mean_b [α (log π_b − log p_b) − min_q_b]`; writes `∂/∂log π_b = α / B` and `∂/∂min_q_b =
/// −1 / B`, and returns the loss. `∂/∂log p_b = −α / B` is the caller's (`−d_log_prob`).
pub fn actor_loss(
    alpha: f32,
    log_prob: &[f32],
    log_prior: Option<&[f32]>,
    min_q: &[f32],
    d_log_prob: &mut Vec<f32>,
    d_min_q: &mut Vec<f32>,
) -> f32 {
    let n = log_prob.len() as f32;
    d_log_prob.clear();
    d_min_q.clear();
    let mut s = 0.0f32;
    for b in 0..log_prob.len() {
        let lp = match log_prior {
            Some(p) => log_prob[b] - p[b],
            None => log_prob[b],
        };
        s += alpha * lp - min_q[b];
        d_log_prob.push(alpha / n);
        d_min_q.push(-1.0 / n);
    }
    s / n
}

/// SB3's temperature loss `−mean_b(log α · (log π_b + H̄))` with `log π` detached; returns `(loss,
/// ∂loss/∂log α = −mean_b(log π_b + H̄))`.
pub fn entropy_coef_loss(log_alpha: f32, log_prob: &[f32], target_entropy: f32) -> (f32, f32) {
    let n = log_prob.len() as f32;
    let (mut s, mut g) = (0.0f32, 0.0f32);
    for lp in log_prob {
        let t = *lp + target_entropy;
        s += log_alpha * t;
        g += t;
    }
    (-(s / n), -(g / n))
}

/// Extra terms an algorithm built on SAC adds to its losses (every method has a no-op default;
/// [`NoTerms`] is plain SAC). Called from the update in this order per gradient step:
/// [`prepare_batch`](Self::prepare_batch), [`log_prior`](Self::log_prior) on `(s', a')`,
/// [`future_value`](Self::future_value), [`critic_extra`](Self::critic_extra),
/// [`log_prior`](Self::log_prior) on `(s, ã)` with its action gradient.
pub trait SoftTerms: Send {
    /// Change or extend the sampled minibatch before anything is computed on it (e.g. replace
    /// the rewards by a learned reward, append demonstration transitions).
    fn prepare_batch(&mut self, _batch: &mut ContinuousBatch) -> Result<()> {
        Ok(())
    }
    /// A log prior `log p(a | s)` for `[batch, obs_dim]` observations and `[batch, d]` actions
    /// in `[−1, 1]`, subtracted from `log π` in the soft value and in the actor loss (CSIL:
    /// the behaviour-cloned policy, making the entropy term a KL). Writes `out` (`[batch]`)
    /// and, when `grad` is given, `∂ log p / ∂a` (`[batch, d]`); returns `false` (writing
    /// nothing) when there is no prior, as for SAC.
    fn log_prior(
        &mut self,
        _obs: &[f32],
        _actions: &[f32],
        _out: &mut Vec<f32>,
        _grad: Option<&mut Vec<f32>>,
    ) -> Result<bool> {
        Ok(false)
    }
    /// Transform of the bootstrapped soft value `V(s')` (CSIL clips it at `MAX_REWARD / (1 −
    /// γ)`); the identity for SAC.
    fn future_value(&self, v: f32) -> f32 {
        v
    }
    /// Extra critic loss terms on the networks before their step: add each term's parameter
    /// gradient into `grads[i]` (network `i`) and return its value (0 for SAC).
    fn critic_extra(
        &mut self,
        _critics: &[Mlp],
        _batch: &ContinuousBatch,
        _grads: &mut [Vec<f32>],
    ) -> Result<f32> {
        Ok(0.0)
    }
}

/// Plain SAC: no extra terms.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTerms;

impl SoftTerms for NoTerms {}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each loss's gradient against central differences (f64 arithmetic on f32 inputs is not
    /// available here, so the step is large and the tolerance loose; the losses are quadratic
    /// or linear, where central differences are exact up to rounding).
    #[test]
    fn loss_gradients_match_finite_differences() {
        let y = [0.5f32, -1.0, 2.0];
        let q = vec![vec![0.1f32, -0.3, 1.2], vec![0.7f32, -1.5, 2.5]];
        let mut dq = vec![Vec::new(), Vec::new()];
        critic_loss(&q, &y, &mut dq);
        let h = 1e-2f32;
        for i in 0..2 {
            for b in 0..3 {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i][b] += h;
                qm[i][b] -= h;
                let mut s = vec![Vec::new(), Vec::new()];
                let f = (critic_loss(&qp, &y, &mut s) - critic_loss(&qm, &y, &mut s)) / (2.0 * h);
                assert!(
                    (f - dq[i][b]).abs() < 1e-4,
                    "critic {i} {b}: {f} vs {}",
                    dq[i][b]
                );
            }
        }
        let lp = [-1.0f32, 0.5, 2.0];
        let prior = [0.2f32, -0.1, 0.0];
        let mq = [3.0f32, 1.0, -2.0];
        let (mut dlp, mut dmq) = (Vec::new(), Vec::new());
        let base = actor_loss(0.3, &lp, Some(&prior), &mq, &mut dlp, &mut dmq);
        for b in 0..3 {
            let mut l2 = lp;
            l2[b] += h;
            let (mut a, mut c) = (Vec::new(), Vec::new());
            let f = (actor_loss(0.3, &l2, Some(&prior), &mq, &mut a, &mut c) - base) / h;
            assert!((f - dlp[b]).abs() < 1e-4);
            let mut m2 = mq;
            m2[b] += h;
            let f = (actor_loss(0.3, &lp, Some(&prior), &m2, &mut a, &mut c) - base) / h;
            assert!((f - dmq[b]).abs() < 1e-4);
        }
        let (l0, g) = entropy_coef_loss(0.2, &lp, -1.0);
        let (l1, _) = entropy_coef_loss(0.2 + h, &lp, -1.0);
        assert!(((l1 - l0) / h - g).abs() < 1e-4);
    }

    #[test]
    fn soft_target_bootstraps_unless_terminated() {
        let mut y = Vec::new();
        soft_target(
            &[1.0, 1.0],
            &[0.0, 1.0],
            0.5,
            &[4.0, 4.0],
            &[2.0, 2.0],
            None,
            0.5,
            &NoTerms,
            &mut y,
        );
        assert_eq!(y, vec![1.0 + 0.5 * (4.0 - 1.0), 1.0]);
        soft_target(
            &[0.0],
            &[0.0],
            1.0,
            &[4.0],
            &[2.0],
            Some(&[2.0]),
            0.5,
            &NoTerms,
            &mut y,
        );
        assert_eq!(y, vec![4.0]);
    }
}
