//! The demonstrator: the soft-optimal policy of the true reward (the notebook's cell "Expert
//! (SPI)": `soft_policy_iteration(reward, transition_matrix, initial, prior_policy,
//! alpha=expert_alpha, gamma=discount)` with `expert_alpha = 0.1` and the uniform prior), and its
//! greedy version (cell "Report results": `greedy_pi`, ties split evenly), which is the policy the
//! demonstrations actually follow.

use super::mdp::Mdp;
use super::soft::{uniform_policy, SoftPolicyIteration, SoftSolution};
use crate::error::Result;

/// The expert's temperature.
pub const EXPERT_ALPHA: f64 = 0.1;

/// The soft expert: 1000 steps of soft policy iteration on `mdp`'s true reward at
/// [`EXPERT_ALPHA`] with the uniform prior.
pub fn soft_expert(mdp: &Mdp) -> Result<SoftSolution> {
    let prior = uniform_policy(mdp.n_states(), mdp.n_actions());
    SoftPolicyIteration::new(&prior, EXPERT_ALPHA).run(mdp, mdp.reward())
}

/// The notebook's `greedy_pi`: in each state, equal probability on the actions whose probability
/// equals the row's maximum, zero elsewhere.
pub fn greedy_policy(policy: &[f64], n_actions: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(policy.len());
    for row in policy.chunks(n_actions) {
        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ties = row.iter().filter(|p| **p == max).count() as f64;
        out.extend(row.iter().map(|p| if *p == max { 1.0 / ties } else { 0.0 }));
    }
    out
}
