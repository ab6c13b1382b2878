//! Continuous-action imitation: coherent soft imitation learning (Watson, Huang & Heess 2023,
//! Algorithm 2, after the reference google-deepmind/csil) and its baselines, on gprl-nn's
//! networks and gprl-rl's SAC losses and replay buffer.
//!
//! - [`policy`]: the `hetstattri` policy (ELU trunk, gprl-nn's stationary heteroscedastic head,
//!   tanh-squashed Gaussian);
//! - [`bc`]: behaviour cloning with the faithful loss;
//! - [`critic`]: the LayerNorm critic and its `‖∂Q/∂a‖` penalty (second order);
//! - [`csil`]: the coherent reward, critic pretraining, the online step;
//! - [`iqlearn`]: IQ-Learn's online inverse soft-Q step;
//! - `actor`: the actor step both share (their priors differ);
//! - [`nets`], [`config`], [`agent`]: the agent behind `gprl imitate --method csil|bc|iqlearn`.

mod actor;
pub mod agent;
pub mod bc;
pub mod config;
pub mod critic;
pub mod csil;
pub mod iqlearn;
pub mod nets;
pub mod policy;

pub use agent::ImitationAgent;
pub use config::{ImitationConfig, Method};
