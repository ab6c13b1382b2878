//! Tabular posterior sampling RL on finite-horizon episodic MDPs.
//!
//! Osband, Russo & Van Roy, "(More) efficient reinforcement learning via posterior sampling"
//! (NeurIPS 2013): keep a posterior over the MDP (here a Dirichlet over each transition row
//! `P(· | s, a)` and a Gaussian over each mean reward `R(s, a)`), sample one MDP at the start of
//! every episode, solve it by backward induction and follow its optimal (time-dependent) policy
//! for the whole episode, then update the posterior with the episode's transitions. The Bayesian
//! regret after `T = τ · episodes` steps is `Õ(τ S √(A T))`.
//!
//! - [`mdp`]: [`mdp::TabularMdp`] (random MDPs, RiverSwim), backward induction, policy values.
//! - [`psrl`]: [`psrl::TabularPosterior`], [`psrl::run_tabular`] (PSRL and an ε-greedy
//!   certainty-equivalent baseline), regret against the true optimal value.

pub mod mdp;
pub mod psrl;

pub use mdp::{Solution, TabularMdp};
pub use psrl::{
    run_tabular, RewardPrior, TabularAgent, TabularConfig, TabularPosterior, TabularRun,
};
