//! The buffers one SAC gradient step reuses (minibatch, both actor passes, critic caches,
//! gradients), held by the agent so that the steady state allocates nothing.

use super::policy::{ActorGrads, ActorPass};
use crate::buffer::ContinuousBatch;
use gprl_nn::Cache;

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
