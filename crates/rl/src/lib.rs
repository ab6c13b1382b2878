//! Value-based reinforcement learning with Gaussian processes and its baselines: GP-Q / GP-SARSA
//! (Algorithm 3.1 of "Interpretable function approximation with Gaussian processes in value-based
//! model-free reinforcement learning"), DQN with Stable-Baselines3 semantics (MLP and linear
//! Q-networks), soft actor-critic for continuous actions (SB3 semantics), a random policy and
//! the train / eval runner. Run files, presets, the agent
//! registry and the comparison of thesis chapter 4 live above this crate, in `gprl-experiments`.
//!
//! Tour:
//! - [`agent`]: the [`agent::Agent`] trait (`act` / `observe` / `update` / `save` / `load`).
//! - [`gpq`]: GP-Q and GP-SARSA (Engel et al. 2005) — one agent, [`gpq::GpqAgent`] (alias
//!   [`gpq::GpSarsa`]), the TD target chosen by [`gpq::Algorithm`] (`Q` / `Sarsa`). Its config is
//!   [`gpq::GpqConfig`] (the algorithm) with a [`gpq::GpqModelConfig`] (the value model,
//!   `[agent.model] kind = "svgp" | "dgp" | "exact"`); the models are behind
//!   [`gpq::models::QModel`]: `gprl_gp`'s SVGP ([`gpq::models::svgp`]) and deep GP
//!   ([`gpq::models::dgp`]), and [`gpq::ExactQModel`] (`gprl_gp`'s exact GP, fixed hyperparameters) for small
//!   budgets. The module is split by verb (config, dataset, act, targets, update, io).
//! - [`dqn`]: DQN (SB3 semantics) on `gprl_nn`'s hand-differentiated f32 MLP with Adam.
//! - [`sac`]: soft actor-critic (SB3 semantics: twin critics, Polyak targets, the tanh-squashed
//!   Gaussian or gSDE, learned or fixed temperature) for continuous actions, split by role
//!   (config, policy, critic, losses, update, agent, io).
//! - [`random`], [`buffer`] (SB3 replay buffers, discrete and continuous actions), [`exploration`] (SB3 linear schedule, behaviour
//!   policies), [`stats`] (one-tailed rank-sum test matching scipy).
//! - [`config`] ([`config::TrainConfig`]: what the training loop needs to know about a run),
//!   [`runner`] (the train / evaluate loops over a `Box<dyn Agent>`, callbacks, peak memory),
//!   [`seeding`] (one seed stream per component), [`error`] ([`RlError`]).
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
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod agent;
pub mod blob;
pub mod buffer;
pub mod chain;
pub mod config;
pub mod dqn;
pub mod error;
pub mod exploration;
pub mod gpq;
pub mod random;
pub mod runner;
pub mod sac;
pub mod seeding;
pub mod stats;

pub use crate::error::{Result, RlError};
