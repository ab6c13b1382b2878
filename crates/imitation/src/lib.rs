//! Imitation learning for gprl: learning a policy from demonstrations.
//!
//! Today this crate holds the tabular experiment of coherent soft imitation learning (CSIL;
//! Watson, Huang & Heess, "Coherent soft imitation learning", NeurIPS 2023, Section 5.1 and
//! Appendix M), after the reference notebook `soft_policy_iteration.ipynb` of
//! google-deepmind/csil. CSIL clones the demonstrator with KL-regularised behaviour cloning,
//! turns the cloned policy into a reward, `α log(π_BC(a | s) / p(a | s))`, for which that policy
//! is soft-optimal (the "coherent" reward), and then runs entropy-regularised RL on that reward.
//! The continuous version ([`continuous`], on demonstrations from [`demos`]) clones with the
//! stationary heteroscedastic policy and runs soft RL on SAC's losses.
//!
//! Tour:
//!
//! - [`tabular`]: exact dynamic programming on the notebook's 10 × 10 grid world —
//!   [`tabular::grid`] (sparse and dense rewards, nominal and windy dynamics),
//!   [`tabular::soft`] (soft policy iteration, soft value iteration),
//!   [`tabular::evaluate`] (the discounted occupancy and the return the paper's table reports),
//!   [`tabular::expert`] and [`tabular::demos`] (the α = 0.1 soft expert, 100 greedy
//!   episodes), [`tabular::bc`] and [`tabular::csil`], the baselines [`tabular::classifier`],
//!   [`tabular::meirl`], [`tabular::gail`], [`tabular::iqlearn`] and [`tabular::ppil`], and
//!   [`tabular::table`] (the method × setting table, `gprl imitate --tabular`).
//! - [`demos`]: the demonstration file format and recording from experts (MPC, SAC actors).
//! - [`continuous`]: continuous CSIL, BC and IQ-Learn agents (`gprl imitate --method`).
//! - [`ImitationError`] (`error`): one typed error enum; [`Result`].
//!
//! ```
//! use gprl_imitation::tabular::{bc, csil, demos, evaluate, expert, soft, Task, Wind};
//!
//! // The sparse task: start in state 0, +20 at the goal 90, −20 at state 30.
//! let mdp = Task::Sparse.mdp(Wind::Nominal)?;
//! let prior = soft::uniform_policy(mdp.n_states(), mdp.n_actions());
//! let teacher = expert::soft_expert(&mdp)?; // soft policy iteration, α = 0.1
//! let data = demos::simulate(&mdp, &teacher.policy, &Task::Sparse.absorbing(), 100,
//!                            demos::DemoRng::Threefry, 0)?;
//! let pi_bc = bc::behaviour_cloning(&data.counts, &prior, mdp.n_actions())?;
//! let learned = csil::csil(&mdp, &pi_bc, &prior)?; // coherent reward, then SPI at α = 1e-3
//! // (1 − γ) × the discounted return, as the paper's table reports it.
//! let ret = evaluate::notebook_return(&mdp, &learned.solution.policy)?;
//! assert!((ret - 1.237).abs() < 5e-4);
//! // Under the windy dynamics (evaluation only) the same policy does worse.
//! let windy = Task::Sparse.mdp(Wind::Windy)?;
//! assert!(evaluate::notebook_return(&windy, &learned.solution.policy)? < ret);
//! # Ok::<(), gprl_imitation::ImitationError>(())
//! ```
#![warn(missing_docs)]

pub mod continuous;
pub mod demos;
pub mod error;
pub mod tabular;

pub use error::{ImitationError, Result};
