//! Policy evaluation as the notebook does it: the normalised discounted state distribution
//! `ρ = (1 − γ) Σ_t γᵗ μ P_πᵗ` and the expected reward under it, `Σ_{s,a} ρ(s) π(a | s) r(s, a)`.
//!
//! That number is `(1 − γ)` times the expected discounted return from the initial distribution
//! (the episodes go on for ever: an absorbing state resets to `μ`). It is what every cell of the
//! notebook's table ("Report results") holds: `policy_eval(π, stationary_distribution(μ, P, π, γ))`.
//! The notebook's `stationary_distribution` iterates
//! `ρ ← normalise(γ Σ_{s,a} ρ(s) π(a | s) P(· | s, a) + (1 − γ) μ)` from `ρ = μ` and stops at the
//! first step that moves no entry by `1e-4` or more (at most 1000 steps): an approximation whose
//! error can reach the third decimal of the return. [`notebook_return`] reproduces it;
//! [`converged_return`] iterates to `1e-15` (the exact value, up to rounding).

use super::mdp::{check_len, Mdp};
use crate::error::Result;

/// The notebook's stopping tolerance of `stationary_distribution`.
pub const NOTEBOOK_TOL: f64 = 1e-4;
/// The notebook's default step limit of `stationary_distribution`.
pub const NOTEBOOK_ITERS: usize = 1000;

/// A discounted state distribution and how it was reached.
#[derive(Clone, Debug)]
pub struct Occupancy {
    /// `ρ(s)`, `[S]`, summing to 1.
    pub distribution: Vec<f64>,
    /// Steps taken.
    pub iters: usize,
    /// Whether the last step moved every entry by less than the tolerance (the notebook prints
    /// "Didn't converge!" when not).
    pub converged: bool,
}

/// The notebook's `stationary_distribution(initial, transition, policy, discount, n_iters)` with
/// its tolerance `tol` (the notebook's is [`NOTEBOOK_TOL`]).
pub fn stationary_distribution(
    mdp: &Mdp,
    policy: &[f64],
    iters: usize,
    tol: f64,
) -> Result<Occupancy> {
    check_len("policy [S, A]", policy, mdp.n_pairs())?;
    let (a, gamma) = (mdp.n_actions(), mdp.gamma());
    let mut rho = mdp.initial().to_vec();
    let mut weights = vec![0.0; mdp.n_pairs()];
    for step in 1..=iters {
        for (pair, w) in weights.iter_mut().enumerate() {
            *w = policy[pair] * rho[pair / a];
        }
        let mut next = mdp.push_forward(&weights);
        for (n, m) in next.iter_mut().zip(mdp.initial()) {
            *n = gamma * *n + (1.0 - gamma) * m;
        }
        let total: f64 = next.iter().sum();
        next.iter_mut().for_each(|n| *n /= total);
        let delta = next
            .iter()
            .zip(&rho)
            .map(|(n, r)| (n - r).abs())
            .fold(0.0, f64::max);
        rho = next;
        if delta < tol {
            return Ok(Occupancy {
                distribution: rho,
                iters: step,
                converged: true,
            });
        }
    }
    Ok(Occupancy {
        distribution: rho,
        iters,
        converged: false,
    })
}

/// The state-action distribution `ρ(s) π(a | s)`, `[S, A]` (the notebook's
/// `jnp.diag(rho) @ pi`).
pub fn state_action_distribution(rho: &[f64], policy: &[f64], n_actions: usize) -> Vec<f64> {
    policy
        .iter()
        .enumerate()
        .map(|(pair, p)| rho[pair / n_actions] * p)
        .collect()
}

/// The notebook's `policy_eval(π, ρ) = Σ_{s,a} r(s, a) ρ(s) π(a | s)`.
pub fn policy_eval(reward: &[f64], policy: &[f64], rho: &[f64], n_actions: usize) -> f64 {
    reward
        .iter()
        .zip(state_action_distribution(rho, policy, n_actions))
        .map(|(r, d)| r * d)
        .sum()
}

/// The return as the notebook's table reports it: [`policy_eval`] of `mdp`'s reward under the
/// notebook's [`stationary_distribution`] (tolerance `1e-4`, at most 1000 steps).
pub fn notebook_return(mdp: &Mdp, policy: &[f64]) -> Result<f64> {
    let rho = stationary_distribution(mdp, policy, NOTEBOOK_ITERS, NOTEBOOK_TOL)?;
    Ok(policy_eval(
        mdp.reward(),
        policy,
        &rho.distribution,
        mdp.n_actions(),
    ))
}

/// `(1 − γ) E[Σ_t γᵗ r_t]` from the initial distribution, to rounding: the same iteration
/// continued to a tolerance of `1e-15` (γ = 0.95 needs about 700 steps).
pub fn converged_return(mdp: &Mdp, policy: &[f64]) -> Result<f64> {
    let rho = stationary_distribution(mdp, policy, 100_000, 1e-15)?;
    Ok(policy_eval(
        mdp.reward(),
        policy,
        &rho.distribution,
        mdp.n_actions(),
    ))
}
