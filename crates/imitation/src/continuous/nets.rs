//! The networks and optimisers an online imitation agent trains (shared by CSIL and IQ-Learn),
//! and the minibatch of demonstration + online rows they train on.

use super::policy::{nn, PolicyGrads, PolicyPass, StationaryPolicy};
use crate::error::Result;
use gprl_nn::{Adam, Cache, Mlp};

/// Adam over a policy's two parameter groups (elementwise the same as one Adam over all).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolicyAdam {
    /// Trunk.
    pub trunk: Adam,
    /// Head.
    pub head: Adam,
}

impl PolicyAdam {
    /// For `p` with learning rate `lr`.
    pub fn new(p: &StationaryPolicy, lr: f32) -> Self {
        Self {
            trunk: Adam::new(p.trunk.num_params(), lr),
            head: Adam::new(p.head.num_params(), lr),
        }
    }
    /// One step.
    pub fn step(&mut self, p: &mut StationaryPolicy, g: &PolicyGrads) -> Result<()> {
        self.trunk.step(&mut p.trunk.params, &g.trunk).map_err(nn)?;
        self.head.step(&mut p.head.params, &g.head).map_err(nn)
    }
}

/// Everything learned.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Nets {
    /// The policy π (CSIL: initialised from π_BC).
    pub policy: StationaryPolicy,
    /// Its optimiser.
    pub policy_adam: PolicyAdam,
    /// The critic Q.
    pub critic: Mlp,
    /// The target critic (CSIL).
    pub critic_target: Mlp,
    /// The critic's optimiser.
    pub critic_adam: Adam,
    /// π_BC, the fixed prior of CSIL's KL (None for IQ-Learn).
    pub bc_policy: Option<StationaryPolicy>,
    /// The coherent reward's policy `π_R` (starts as π_BC, refined online; CSIL).
    pub reward_policy: Option<StationaryPolicy>,
}

/// One minibatch: the demonstration rows first, then the online rows (actions in `[−1, 1]`).
#[derive(Clone, Debug, Default)]
pub struct Minibatch {
    /// `[n, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[n, d]`.
    pub actions: Vec<f32>,
    /// `[n, obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[n]`.
    pub dones: Vec<f32>,
    /// Rows that are demonstrations (the first ones).
    pub n_demo: usize,
}

impl Minibatch {
    /// Rows.
    pub fn len(&self) -> usize {
        self.dones.len()
    }
    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.dones.is_empty()
    }
}

/// Reusable buffers of an update.
#[derive(Clone, Debug, Default)]
pub struct Work {
    /// Policy passes.
    pub pass: PolicyPass,
    /// Second policy pass.
    pub pass2: PolicyPass,
    /// Prior / reward policy pass.
    pub prior: PolicyPass,
    /// Policy gradients.
    pub grads: Option<PolicyGrads>,
    /// Reward policy gradients.
    pub rgrads: Option<PolicyGrads>,
    /// Critic caches.
    pub cache: Cache,
    /// Second critic cache.
    pub cache2: Cache,
    /// Third.
    pub cache3: Cache,
    /// Critic inputs.
    pub x: Vec<f32>,
    /// Critic gradient.
    pub cgrad: Vec<f32>,
    /// Scratch critic gradient.
    pub cgrad2: Vec<f32>,
    /// Penalty buffers.
    pub penalty: super::critic::PenaltyWork,
    /// The step's vectors.
    pub s: Scratch,
}

/// The per-step vectors of an update, reused so that a step allocates nothing once warm.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    /// Standard normal draws of a policy sample.
    pub noise: Vec<f32>,
    /// Rewards.
    pub r: Vec<f32>,
    /// Gradient of the reward refinement loss in the rewards.
    pub dr: Vec<f32>,
    /// Target Q at the next states.
    pub qn: Vec<f32>,
    /// Soft values at the next states.
    pub vn: Vec<f32>,
    /// TD targets.
    pub y: Vec<f32>,
    /// Loss gradients in Q.
    pub dq: Vec<f32>,
    /// Loss gradients in the next-state Q (IQ-Learn).
    pub dqn: Vec<f32>,
    /// Loss gradients in the initial-state Q (IQ-Learn).
    pub dv0: Vec<f32>,
    /// Q at the actor's draws.
    pub qa: Vec<f32>,
    /// The actor's prior log-density per row.
    pub prior_lp: Vec<f32>,
    /// Actor loss gradient in the draws' log-densities.
    pub d_logp: Vec<f32>,
    /// Actor loss gradient in Q.
    pub d_minq: Vec<f32>,
    /// Critic input gradient.
    pub gin: Vec<f32>,
    /// Actor loss gradient in the draws' actions.
    pub d_action: Vec<f32>,
    /// Minibatch row indices.
    pub idx: Vec<usize>,
    /// The critic loss's per-critic gradient (one critic).
    pub dq1: Vec<Vec<f32>>,
    /// Q of the one critic, as the loss takes it.
    pub q1: Vec<Vec<f32>>,
}
