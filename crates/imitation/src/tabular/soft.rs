//! Entropy- (KL-) regularised dynamic programming: the prior-weighted softmax, the notebook's
//! soft policy iteration, and a converged soft value iteration with its Bellman residual.
//!
//! With temperature `α` and prior `p(a | s)` the soft-optimal policy of a reward `r` is
//! `π(a | s) ∝ p(a | s) exp(Q(s, a) / α)`, where `Q(s, a) = r(s, a) + γ E_{s'}[V(s')]` and
//! `V(s) = α log Σ_a p(a | s) exp(Q(s, a) / α) = E_π[Q] − α KL(π(· | s) ‖ p(· | s))`.

use super::mdp::{check_len, check_rows, Mdp};
use crate::error::{ImitationError, Result};

/// The notebook's `EPS = 1e-6` ("avoid nans"), added inside `log(EPS + π)`, to the BC policy and
/// to the GAIL classifier's logarithms.
pub const EPS: f64 = 1e-6;

/// A policy with its soft values: `policy` and `q` are `[S, A]`, `v` is `[S]`.
#[derive(Clone, Debug)]
pub struct SoftSolution {
    /// `π(a | s)`, `[S, A]`.
    pub policy: Vec<f64>,
    /// `Q(s, a)`, `[S, A]`.
    pub q: Vec<f64>,
    /// `V(s)`, `[S]`.
    pub v: Vec<f64>,
}

/// The notebook's `softmax(values, temperature, prior)`: per state,
/// `softmax_a(values(s, a) / temperature + log prior(s, a))` (max-subtracted, as
/// `jax.nn.softmax`). `values` and `prior` are `[S, A]`, the result too.
pub fn softmax(values: &[f64], temperature: f64, prior: &[f64], n_actions: usize) -> Vec<f64> {
    let mut out: Vec<f64> = values
        .iter()
        .zip(prior)
        .map(|(v, p)| v / temperature + p.ln())
        .collect();
    for row in out.chunks_mut(n_actions) {
        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        row.iter_mut().for_each(|x| *x = (*x - max).exp());
        let total: f64 = row.iter().sum();
        row.iter_mut().for_each(|x| *x /= total);
    }
    out
}

/// The uniform policy `1 / A`, `[S, A]` (the notebook's `prior_policy`).
pub fn uniform_policy(n_states: usize, n_actions: usize) -> Vec<f64> {
    vec![1.0 / n_actions as f64; n_states * n_actions]
}

/// `α log Σ_a p(a | s) exp(q(s, a) / α)` per state (stable), `[S]`.
pub fn soft_max_value(q: &[f64], prior: &[f64], alpha: f64, n_actions: usize) -> Vec<f64> {
    q.chunks(n_actions)
        .zip(prior.chunks(n_actions))
        .map(|(qs, ps)| {
            let logits: Vec<f64> = qs.iter().zip(ps).map(|(q, p)| q / alpha + p.ln()).collect();
            let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let sum: f64 = logits.iter().map(|l| (l - max).exp()).sum();
            alpha * (max + sum.ln())
        })
        .collect()
}

fn check_alpha(alpha: f64) -> Result<()> {
    if alpha.is_finite() && alpha > 0.0 {
        Ok(())
    } else {
        Err(ImitationError::InvalidConfig {
            field: "alpha",
            value: alpha.to_string(),
            reason: "the temperature must be finite and > 0",
        })
    }
}

/// The notebook's `soft_policy_iteration` (cell "Setup and define MDPs"), step for step:
///
/// ```text
/// π ← π_init (uniform by default), q ← q_init (zeros by default)
/// repeat iters times:
///     kl(s) = Σ_a π (log p − log(EPS + π))
///     v(s)  = Σ_a q π + α kl(s)
///     q     = r + γ P v + (1 − γ) Σ_s μ(s) v(s)
///     π     = softmax(q, α, p)
/// return π, q, v
/// ```
///
/// The last term adds the same constant to every `q(s, a)`; it changes no policy (the softmax
/// is shift-invariant), but it is not a fixed point of the iteration: each step adds
/// `(1 − γ) μᵀv*` more, so after `n` steps `q` is the soft Q function plus about
/// `n (1 − γ) μᵀv*`. The policy converges like value iteration (factor `γ` a step). For the
/// converged soft Q function itself use [`soft_value_iteration`].
#[derive(Clone, Debug)]
pub struct SoftPolicyIteration<'a> {
    /// Temperature `α > 0`.
    pub alpha: f64,
    /// The prior `p(a | s)`, `[S, A]`.
    pub prior: &'a [f64],
    /// Iterations (the notebook's `n_iters`, 1000 by default).
    pub iters: usize,
    /// Initial policy (`pi_init`; uniform when `None`).
    pub pi_init: Option<&'a [f64]>,
    /// Initial Q table (`q_init`; zeros when `None`).
    pub q_init: Option<&'a [f64]>,
}

impl<'a> SoftPolicyIteration<'a> {
    /// The notebook's defaults: 1000 iterations from the uniform policy and `q = 0`.
    pub fn new(prior: &'a [f64], alpha: f64) -> Self {
        Self {
            alpha,
            prior,
            iters: 1000,
            pi_init: None,
            q_init: None,
        }
    }

    /// With `iters` iterations.
    pub fn iters(mut self, iters: usize) -> Self {
        self.iters = iters;
        self
    }

    /// Starting from the policy `pi`.
    pub fn pi_init(mut self, pi: &'a [f64]) -> Self {
        self.pi_init = Some(pi);
        self
    }

    /// Starting from the Q table `q`.
    pub fn q_init(mut self, q: &'a [f64]) -> Self {
        self.q_init = Some(q);
        self
    }

    /// Run on `mdp`'s dynamics with the reward `reward` (`[S, A]`; not necessarily the MDP's).
    pub fn run(&self, mdp: &Mdp, reward: &[f64]) -> Result<SoftSolution> {
        let (n, a) = (mdp.n_pairs(), mdp.n_actions());
        check_alpha(self.alpha)?;
        check_len("reward [S, A]", reward, n)?;
        check_len("prior [S, A]", self.prior, n)?;
        check_rows("prior", self.prior, a)?;
        let mut pi = match self.pi_init {
            Some(p) => {
                check_len("pi_init [S, A]", p, n)?;
                p.to_vec()
            }
            None => uniform_policy(mdp.n_states(), a),
        };
        let mut q = match self.q_init {
            Some(q) => {
                check_len("q_init [S, A]", q, n)?;
                q.to_vec()
            }
            None => vec![0.0; n],
        };
        let log_prior: Vec<f64> = self.prior.iter().map(|p| p.ln()).collect();
        let (alpha, gamma) = (self.alpha, mdp.gamma());
        let mut v = vec![0.0; mdp.n_states()];
        for _ in 0..self.iters {
            for (s, vs) in v.iter_mut().enumerate() {
                let row = s * a..(s + 1) * a;
                let kl: f64 = pi[row.clone()]
                    .iter()
                    .zip(&log_prior[row.clone()])
                    .map(|(p, lp)| p * (lp - (EPS + p).ln()))
                    .sum();
                let qpi: f64 = q[row.clone()]
                    .iter()
                    .zip(&pi[row])
                    .map(|(q, p)| q * p)
                    .sum();
                *vs = qpi + alpha * kl;
            }
            let next = mdp.expected_next(&v);
            let shift = (1.0 - gamma) * mdp.initial_mean(&v);
            for ((q, r), e) in q.iter_mut().zip(reward).zip(&next) {
                *q = r + gamma * e + shift;
            }
            pi = softmax(&q, alpha, self.prior, a);
        }
        Ok(SoftSolution { policy: pi, q, v })
    }
}

/// A converged soft value iteration: its solution, the iterations it took and the Bellman
/// residual of its Q table.
#[derive(Clone, Debug)]
pub struct SoftValueIteration {
    /// `π ∝ p exp(Q / α)`, the soft Q function and `V = α log Σ p exp(Q / α)`.
    pub solution: SoftSolution,
    /// Iterations run.
    pub iters: usize,
    /// `max |Q − (r + γ P V(Q))|` at the end ([`soft_bellman_residual`]).
    pub residual: f64,
}

/// Soft value iteration to convergence: `Q ← r + γ P V(Q)`, `V(Q) = α log Σ_a p exp(Q / α)`,
/// from `Q = 0`, until the largest change of `Q` is at most `tol · max(1, max |Q|)` (the update is
/// a `γ`-contraction in the max norm, so the residual then is at most that too) or `max_iters`.
pub fn soft_value_iteration(
    mdp: &Mdp,
    reward: &[f64],
    prior: &[f64],
    alpha: f64,
    tol: f64,
    max_iters: usize,
) -> Result<SoftValueIteration> {
    let (n, a) = (mdp.n_pairs(), mdp.n_actions());
    check_alpha(alpha)?;
    check_len("reward [S, A]", reward, n)?;
    check_len("prior [S, A]", prior, n)?;
    check_rows("prior", prior, a)?;
    let mut q = vec![0.0; n];
    let mut iters = 0;
    while iters < max_iters {
        iters += 1;
        let v = soft_max_value(&q, prior, alpha, a);
        let next = mdp.expected_next(&v);
        let mut change: f64 = 0.0;
        let mut scale: f64 = 1.0;
        for ((q, r), e) in q.iter_mut().zip(reward).zip(&next) {
            let new = r + mdp.gamma() * e;
            change = change.max((new - *q).abs());
            scale = scale.max(new.abs());
            *q = new;
        }
        if change <= tol * scale {
            break;
        }
    }
    let v = soft_max_value(&q, prior, alpha, a);
    let policy = softmax(&q, alpha, prior, a);
    let residual = soft_bellman_residual(mdp, reward, prior, alpha, &q);
    Ok(SoftValueIteration {
        solution: SoftSolution { policy, q, v },
        iters,
        residual,
    })
}

/// `max_{s,a} |Q(s, a) − (r(s, a) + γ Σ_s' P(s' | s, a) V(s'))|` with
/// `V = α log Σ_a p exp(Q / α)`: zero exactly at the soft Bellman fixed point.
pub fn soft_bellman_residual(
    mdp: &Mdp,
    reward: &[f64],
    prior: &[f64],
    alpha: f64,
    q: &[f64],
) -> f64 {
    let v = soft_max_value(q, prior, alpha, mdp.n_actions());
    let next = mdp.expected_next(&v);
    q.iter()
        .zip(reward)
        .zip(&next)
        .map(|((q, r), e)| (q - r - mdp.gamma() * e).abs())
        .fold(0.0, f64::max)
}
