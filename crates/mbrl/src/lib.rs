//! Model-based RL on Bayesian dynamics models: posterior sampling RL (PSRL; Osband et al. 2013,
//! "(More) efficient reinforcement learning via posterior sampling"), K-sample PSRL, the
//! certainty-equivalent mean model, and posterior sampling active learning (PSAL), planning
//! with the control crate's planners on models from `gprl-models`.

pub mod error;

pub use error::{MbrlError, Result};
