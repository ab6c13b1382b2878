//! The types of one SAC gradient step: the injected noise, the reported losses, and the buffers
//! reused across steps (apart from [`super::update`], so that the agent can own a workspace
//! without importing the update).

use super::policy::{ActorGrads, ActorPass};
use crate::buffer::ContinuousBatch;
use gprl_nn::Cache;

/// The injected randomness of one gradient step (drawn from the agent's training stream by
/// [`super::Sac::train`], or given by a test).
#[derive(Clone, Debug, PartialEq)]
pub enum StepNoise {
    /// Squashed Gaussian: standard normals for the draw at `s` and for the one at `s'` (each
    /// `[batch, d]`).
    Gaussian {
        /// For `ã ~ π(·|s)`.
        obs: Vec<f32>,
        /// For `a' ~ π(·|s')`.
        next_obs: Vec<f32>,
    },
    /// gSDE: the standard normals `E` (`[k, d]`) of the step's noise matrix, shared by both
    /// draws (SB3 calls `reset_noise()` once per gradient step).
    Sde {
        /// `E`.
        matrix: Vec<f32>,
    },
}

/// What one gradient step reports (SB3's `train/*` logs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// The critic loss (plus any extra terms).
    pub critic_loss: f32,
    /// The actor loss.
    pub actor_loss: f32,
    /// α used in this step.
    pub ent_coef: f32,
    /// The temperature loss (learned α only).
    pub ent_coef_loss: Option<f32>,
}

/// Buffers reused across gradient steps.
#[derive(Default)]
pub(super) struct Workspace {
    pub(super) batch: ContinuousBatch,
    pub(super) pass: ActorPass,
    pub(super) next_pass: ActorPass,
    pub(super) x: Vec<f32>,
    pub(super) caches: Vec<Cache>,
    pub(super) q: Vec<Vec<f32>>,
    pub(super) dq: Vec<Vec<f32>>,
    pub(super) grads: Vec<Vec<f32>>,
    pub(super) min: Vec<f32>,
    pub(super) arg: Vec<usize>,
    pub(super) y: Vec<f32>,
    pub(super) prior: Vec<f32>,
    pub(super) prior_grad: Vec<f32>,
    pub(super) d_logp: Vec<f32>,
    pub(super) d_minq: Vec<f32>,
    pub(super) d_action: Vec<f32>,
    pub(super) gout: Vec<f32>,
    pub(super) gin: Vec<f32>,
    pub(super) rows: Vec<usize>,
    pub(super) sub: Cache,
    pub(super) actor_grads: ActorGrads,
}
