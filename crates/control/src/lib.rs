//! Monte Carlo posterior policy iteration with Gaussian-process action priors.
//!
//! Part 1 of J. Watson, "Inference, Models and Priors for Control" (thesis defence), after
//! Watson & Peters, "Inferring smooth control: Monte Carlo posterior policy iteration with
//! Gaussian processes", CoRL 2022 (reference code: github.com/JoeMWatson/
//! monte-carlo-posterior-policy-iteration). Sample action sequences from a prior, weight them by
//! return (a pseudo-posterior), refit the prior, repeat.
//!
//! Layout: [`weights`] (E-step: CEM, MPPI, AIS, REPS, LBPS, ESSPS temperature rules), [`priors`]
//! (search distributions and M-steps: Gaussian, coloured noise, the GP matrix-normal prior with
//! its time shift), [`solver`] (the iteration), [`blackbox`] (test functions, `optimize`).
//!
//! ```
//! use gprl_control::blackbox::{optimize, OptimizeConfig, TestFunction};
//! use gprl_control::solver::Method;
//! let mut cfg = OptimizeConfig::new(TestFunction::Rastrigin, Method::Lbps, 0);
//! cfg.iters = 20;
//! let res = optimize(&cfg)?;
//! assert!(res.final_cost < 10.0);
//! # Ok::<(), gprl_control::ControlError>(())
//! ```
pub mod blackbox;
pub mod error;
pub mod linalg;
pub mod metrics;
pub mod mpc;
pub mod priors;
pub mod solver;
pub mod weights;

pub use error::{ControlError, Result};
pub use solver::{IterStats, Method, MethodConfig};
