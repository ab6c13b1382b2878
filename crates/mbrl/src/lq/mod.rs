//! Posterior sampling for linear-quadratic control.
//!
//! `x_{t+1} = A x_t + B u_t + w_t`, `w_t ~ N(0, σ² I)`, known stage cost `xᵀ Q x + uᵀ R u`,
//! unknown `Θ = [A B]`. Thompson sampling for LQ (Abbasi-Yadkori & Szepesvári, "Bayesian optimal
//! control of smoothly parameterized systems", UAI 2015; Ouyang, Gagrani & Jain, "Learning-based
//! control of unknown linear systems with Thompson sampling", 2017 — TSDE): at the start of each
//! episode sample `Θ̃` from the posterior of a Bayesian linear regression, solve the
//! **infinite-horizon (average-cost)** discrete algebraic Riccati equation of `Θ̃`, and act with
//! its gain `u = −K̃ x` until the episode ends.
//!
//! - [`lqr`]: [`lqr::LqSystem`], [`lqr::dare`] (Riccati value iteration), the closed-loop
//!   average cost of a gain, and expected costs of a gain from a given state.
//! - [`psrl`]: [`psrl::BayesLinReg`] (matrix-normal posterior with a shared row precision),
//!   [`psrl::run_lq_psrl`] with fixed-length or TSDE episodes; regret against the true
//!   system's optimal LQR in closed form.

pub mod lqr;
pub mod psrl;

pub use lqr::{dare, scalar_riccati, LqSystem, Riccati};
pub use psrl::{log_log_slope, run_lq_psrl, BayesLinReg, EpisodeSchedule, LqPsrlConfig, LqRun};
