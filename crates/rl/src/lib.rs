//! Value-based reinforcement learning with Gaussian processes and its baselines: GP-Q / GP-SARSA
//! (Algorithm 3.1 of "Interpretable function approximation with Gaussian processes in value-based
//! model-free reinforcement learning"), DQN with Stable-Baselines3 semantics (MLP and linear
//! Q-networks), a random policy, the train / eval runner and the comparison of thesis chapter 4.
//!
//! Tour:
//! - [`agent`]: the [`agent::Agent`] trait (`act` / `observe` / `update` / `save` / `load`).
//! - [`gpq`]: GP-Q and GP-SARSA over a [`gpq::model::QModel`] ([`gpq_models`]: `gprl_gp`'s SVGP and
//!   deep GP; [`gpq::model::ExactRbf`]: a fixed-hyperparameter exact GP for small budgets).
//! - [`dqn`]: DQN (SB3 semantics) on `gprl_nn`'s hand-differentiated f32 MLP with Adam.
//! - [`random`], [`buffer`] (SB3 replay buffer), [`exploration`] (SB3 linear schedule, behaviour
//!   policies), [`stats`] (one-tailed rank-sum test matching scipy).
//! - [`config`] (TOML run configs, unknown keys rejected, `validate()`), [`presets`] (the files of
//!   `configs/`, embedded), [`runner`] (train / evaluate loops, callbacks, peak memory),
//!   [`results`] (atomic run directories, `eval_run`), [`compare`] (Tables 4.1-4.4).
//! - [`chain`]: a tiny chain MDP for tests and examples.
//!
//! ```
//! use gprl_rl::{agent::{Agent, Mode}, random::RandomAgent, chain::ChainEnv};
//! use gprl_envs::Env;
//! let mut env = ChainEnv::new(5, 0.2, 50);
//! let mut agent = RandomAgent::new(&env.action_space(), 0)?;
//! let obs = env.reset(Some(0))?;
//! let a = agent.act(&obs, Mode::Explore)?;
//! let step = env.step(&a)?;
//! assert!(step.reward >= 0.0);
//! # Ok::<(), gprl_rl::RlError>(())
//! ```
// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod agent;
pub mod buffer;
pub mod chain;
pub mod config;
pub mod dqn;
pub mod error;
pub mod exploration;
pub mod gpq;
pub mod gpq_models;
pub mod random;
pub mod runner;
pub mod seeding;
pub mod stats;

pub use crate::error::{Result, RlError};
