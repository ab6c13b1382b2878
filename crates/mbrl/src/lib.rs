//! Model-based RL on Bayesian dynamics models: posterior sampling RL (PSRL; Osband et al. 2013,
//! "(More) efficient reinforcement learning via posterior sampling"), K-sample PSRL, the
//! certainty-equivalent mean model, and posterior sampling active learning (PSAL), planning
//! with the control crate's planners on models from `gprl-models`.
//!
//! - [`tabular`]: PSRL on finite-horizon tabular MDPs (Dirichlet / Gaussian posteriors,
//!   backward induction), regret against the true optimum.
//! - [`lq`]: PSRL on linear-quadratic systems (Abbasi-Yadkori & Szepesvári 2015; Ouyang,
//!   Gagrani & Jain 2017): Bayesian linear regression on `Θ = [A B]`, the discrete algebraic
//!   Riccati equation, regret against the true system's optimal LQR.
//! - [`config`], [`planning`], [`run`]: the deep loop — [`run::run_mbrl`] on any
//!   [`gprl_models::DynamicsModel`] and plant ([`gprl_envs::Env`]) with the strategies of
//!   [`config::Strategy`] (PSRL, K-PSRL, mean model, PSAL), MPC by [`gprl_control::mpc::Planner`].
//! - [`policy`]: acting with a fitted model after the loop ([`ModelPolicy`]: MPC on its mean or
//!   one posterior sample).
//!
//! See `docs/design/psrl.md` for the strategies, the PSAL objective and how episodes are
//! counted.
//!
//! PSRL on RiverSwim: the second half of 200 episodes adds far less regret than the first.
//!
//! ```
//! use gprl_mbrl::tabular::{run_tabular, TabularAgent, TabularConfig, TabularMdp};
//! let mdp = TabularMdp::river_swim(6, 20, 0.1);
//! let run = run_tabular(&mdp, &TabularConfig::new(TabularAgent::Psrl, 200, 0))?;
//! let r = &run.cumulative_regret;
//! assert!(r[199] - r[99] < 0.5 * r[99], "{} then {}", r[99], r[199]);
//! # Ok::<(), gprl_mbrl::MbrlError>(())
//! ```
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod error;
pub mod linalg;
pub mod lq;
pub mod planning;
pub mod policy;
pub mod run;
pub mod tabular;

pub use config::{MbrlConfig, PsalObjective, Strategy};
pub use error::{MbrlError, Result};
pub use policy::{ModelPolicy, PolicyModel};
pub use run::{held_out_error, run_mbrl, EpisodeRecord, HeldOutError, MbrlRun, Phase, RunHooks};
