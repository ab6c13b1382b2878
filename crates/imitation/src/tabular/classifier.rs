//! Offline classifier-style IRL (ORIL, an "ideal" SQIL; the notebook's cell "Offline
//! Classifier-style IRL (i.e. ORIL, ideal SQIL, ...)"): reward 1 on every state-action pair the
//! demonstrations visited, 0 elsewhere, then soft policy iteration at `α = 0.01` from the BC
//! policy:
//!
//! ```text
//! classifier_reward = (experience.sum(0) > 0)
//! classifier_pi = soft_policy_iteration(classifier_reward, α = 0.01, pi_init = bc_pi)
//! ```

use super::mdp::{check_len, Mdp};
use super::soft::{SoftPolicyIteration, SoftSolution};
use crate::error::Result;

/// The notebook's `new_alpha`.
pub const ALPHA: f64 = 0.01;

/// The classifier reward `1[count(s, a) > 0]`.
pub fn classifier_reward(counts: &[f64]) -> Vec<f64> {
    counts
        .iter()
        .map(|c| if *c > 0.0 { 1.0 } else { 0.0 })
        .collect()
}

/// Classifier IRL from the demonstration counts and the BC policy.
pub fn classifier_irl(
    mdp: &Mdp,
    counts: &[f64],
    bc: &[f64],
    prior: &[f64],
) -> Result<SoftSolution> {
    check_len("counts [S, A]", counts, mdp.n_pairs())?;
    let reward = classifier_reward(counts);
    SoftPolicyIteration::new(prior, ALPHA)
        .pi_init(bc)
        .run(mdp, &reward)
}
