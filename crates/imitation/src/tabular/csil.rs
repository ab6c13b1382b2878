//! Coherent soft imitation learning, tabular (the notebook's cell "Coherent Soft Imitation
//! Learning (CSIL)"; Watson, Huang & Heess, "Coherent soft imitation learning", NeurIPS 2023):
//!
//! ```text
//! csil_reward = 1.0 · (log bc_pi − log prior_policy)          # the coherent reward, α = 1
//! csil_pi = soft_policy_iteration(csil_reward, α = 1e-3,
//!                                 pi_init = bc_pi, q_init = csil_reward)
//! ```
//!
//! With `α = 1` the BC policy is soft-optimal for its own coherent reward (the reward is the
//! soft advantage of π_BC up to a shaping potential); re-solving at a lower temperature (1e-3)
//! makes the policy nearly greedy for that reward, which carries the demonstrator's choices into
//! states the demonstrations never visited, through the dynamics.

use super::mdp::{check_len, Mdp};
use super::soft::{SoftPolicyIteration, SoftSolution};
use crate::error::Result;

/// The coherent reward's scale (`csil_alpha = 1.` when the reward is built).
pub const REWARD_ALPHA: f64 = 1.0;
/// The temperature of the policy iteration (`csil_alpha = 1e-3` when it is solved).
pub const POLICY_ALPHA: f64 = 1e-3;

/// CSIL's result: the policy (with its soft values) and the coherent reward.
#[derive(Clone, Debug)]
pub struct Csil {
    /// The policy after soft policy iteration on the coherent reward.
    pub solution: SoftSolution,
    /// `α log(π_BC / p)`, `[S, A]`.
    pub reward: Vec<f64>,
}

/// The coherent reward `alpha · (log π_BC − log p)`.
pub fn coherent_reward(bc: &[f64], prior: &[f64], alpha: f64) -> Result<Vec<f64>> {
    check_len("prior [S, A]", prior, bc.len())?;
    Ok(bc
        .iter()
        .zip(prior)
        .map(|(b, p)| alpha * (b.ln() - p.ln()))
        .collect())
}

/// CSIL from the BC policy `bc` with prior `prior` on `mdp`'s dynamics.
pub fn csil(mdp: &Mdp, bc: &[f64], prior: &[f64]) -> Result<Csil> {
    check_len("bc policy [S, A]", bc, mdp.n_pairs())?;
    let reward = coherent_reward(bc, prior, REWARD_ALPHA)?;
    let solution = SoftPolicyIteration::new(prior, POLICY_ALPHA)
        .pi_init(bc)
        .q_init(&reward)
        .run(mdp, &reward)?;
    Ok(Csil { solution, reward })
}
