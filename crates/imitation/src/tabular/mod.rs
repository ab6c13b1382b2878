//! The tabular experiment of the CSIL paper (Section 5.1 and Appendix M), after its reference
//! notebook `soft_policy_iteration.ipynb` (google-deepmind/csil): exact, entropy-regularised
//! dynamic programming on a 10 × 10 grid world, with known dynamics, so that the imitation
//! methods differ only in what they do with the demonstrations.
//!
//! One file per role, each citing the notebook cell it follows:
//!
//! - [`mdp`]: [`Mdp`], dense arrays `[S, A, S]` with their sparse successors;
//! - [`grid`]: the grid world — [`Task`] (sparse, dense), [`Wind`] (nominal, windy);
//! - [`soft`]: the prior-weighted softmax, the notebook's [`SoftPolicyIteration`], a converged
//!   [`soft_value_iteration`] and the [`soft_bellman_residual`];
//! - [`evaluate`]: the discounted state distribution and the return the table reports;
//! - [`expert`]: the soft-optimal demonstrator (α = 0.1) and its greedy version;
//! - [`jax_random`] and [`demos`]: the demonstrations (100 greedy episodes, JAX's Threefry
//!   stream bit for bit or ChaCha8);
//! - [`bc`] (count-based behaviour cloning), [`csil`] (the coherent reward, then soft policy
//!   iteration), and the baselines [`classifier`], [`meirl`], [`gail`], [`iqlearn`], [`ppil`];
//! - [`table`]: the method × setting table of returns beside the reference values.

pub mod bc;
pub mod classifier;
pub mod csil;
pub mod demos;
pub mod evaluate;
pub mod expert;
pub mod gail;
pub mod grid;
pub mod iqlearn;
pub mod jax_random;
pub mod mdp;
pub mod meirl;
pub mod ppil;
pub mod soft;
pub mod table;

pub use grid::{Task, Wind};
pub use mdp::Mdp;
pub use soft::{soft_bellman_residual, soft_value_iteration, SoftPolicyIteration, SoftSolution};
pub use table::{tabular_table, Method, Setting, TabularConfig, TabularTable};
