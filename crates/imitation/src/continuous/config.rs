//! Hyperparameters of the continuous imitation agents (`[agent] type = "imitation"`), with the
//! reference's values where gprl keeps them and the documented reductions for two cores
//! (`docs/design/csil-continuous.md`).

use super::bc::BcConfig;
use super::policy::PolicyConfig;
use crate::error::{ImitationError, Result};

/// Which method an imitation agent runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Coherent soft imitation learning: BC, coherent reward, critic pretraining, online soft RL.
    Csil,
    /// Behaviour cloning only (the hetstattri policy after the faithful BC loss).
    Bc,
    /// IQ-Learn (Garg et al. 2021), online, χ² inverse soft-Q objective.
    Iqlearn,
}

impl Method {
    /// The CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Csil => "csil",
            Method::Bc => "bc",
            Method::Iqlearn => "iqlearn",
        }
    }
    /// From the CLI name.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "csil" => Ok(Method::Csil),
            "bc" => Ok(Method::Bc),
            "iqlearn" => Ok(Method::Iqlearn),
            other => Err(ImitationError::UnknownName {
                what: "method",
                name: other.into(),
                expected: "csil, bc, iqlearn".into(),
            }),
        }
    }
}

fn d_critic() -> Vec<usize> {
    vec![64, 64]
}

/// The agent's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImitationConfig {
    /// The method.
    pub method: Method,
    /// The demonstration file (read when training starts; evaluation does not need it).
    pub demos: String,
    /// Use only the first `n` demonstrated episodes.
    #[serde(default)]
    pub n_demos: Option<usize>,
    /// Policy sizes.
    #[serde(default)]
    pub policy: PolicyConfig,
    /// Critic hidden widths (reference [256, 256]).
    #[serde(default = "d_critic")]
    pub critic_hidden: Vec<usize>,
    /// BC pretraining.
    #[serde(default)]
    pub bc: BcConfig,
    /// Critic pretraining steps (CSIL; reference 5 000).
    pub critic_pretrain_steps: usize,
    /// Critic pretraining Adam learning rate (reference 1e-4).
    pub critic_pretrain_lr: f64,
    /// Discount γ (0.99).
    pub gamma: f64,
    /// Polyak τ of the target critic (0.005).
    pub tau: f64,
    /// Actor Adam learning rate (3e-4).
    pub actor_lr: f64,
    /// Critic Adam learning rate (3e-4).
    pub critic_lr: f64,
    /// Reward refinement SGD learning rate (CSIL, 1e-3).
    pub reward_lr: f64,
    /// Fixed entropy coefficient (0.01).
    pub ent_coef: f64,
    /// Online and demonstration rows per minibatch, each (256 + 256).
    pub batch_size: usize,
    /// Env steps before the first online update (reference: replay minimum 10 000).
    pub learning_starts: u64,
    /// Replay capacity.
    pub buffer_size: usize,
    /// CSIL's negative reward variant for minimum-time tasks (`− MAX_REWARD`, future value ≤ 0).
    pub negative_reward: bool,
    /// Weight of `‖∂Q/∂a‖` in the critic loss (1.0).
    pub grad_penalty: f64,
    /// Weight of the online KL estimate in the reward refinement (1.0).
    pub kl_scale: f64,
}

impl ImitationConfig {
    /// The defaults for `method` with the demonstrations at `demos`.
    pub fn new(method: Method, demos: &str) -> Self {
        Self {
            method,
            demos: demos.into(),
            n_demos: None,
            policy: PolicyConfig::default(),
            critic_hidden: d_critic(),
            bc: BcConfig::default(),
            critic_pretrain_steps: 2_000,
            critic_pretrain_lr: 1e-4,
            gamma: 0.99,
            tau: 0.005,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            reward_lr: 1e-3,
            ent_coef: 0.01,
            batch_size: 256,
            learning_starts: 1_000,
            buffer_size: 100_000,
            negative_reward: false,
            grad_penalty: 1.0,
            kl_scale: 1.0,
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, value: String, reason: &'static str| {
            Err(ImitationError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if !(self.gamma > 0.0 && self.gamma < 1.0) {
            return bad("gamma", self.gamma.to_string(), "must be in (0, 1)");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", self.tau.to_string(), "must be in (0, 1]");
        }
        for (f, v) in [
            ("actor_lr", self.actor_lr),
            ("critic_lr", self.critic_lr),
            ("critic_pretrain_lr", self.critic_pretrain_lr),
            ("bc.learning_rate", self.bc.learning_rate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, v.to_string(), "must be finite and > 0");
            }
        }
        for (f, v) in [
            ("ent_coef", self.ent_coef),
            ("grad_penalty", self.grad_penalty),
            ("kl_scale", self.kl_scale),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, v.to_string(), "must be finite and >= 0");
            }
        }
        if self.batch_size == 0 || self.bc.batch_size == 0 || self.buffer_size == 0 {
            return bad(
                "batch_size / bc.batch_size / buffer_size",
                "0".into(),
                "must be >= 1",
            );
        }
        if self.critic_hidden.is_empty() || self.critic_hidden.contains(&0) {
            return bad(
                "critic_hidden",
                format!("{:?}", self.critic_hidden),
                "needs >= 1 non-zero width",
            );
        }
        if self.policy.hidden.contains(&0)
            || self.policy.bottleneck == 0
            || self.policy.features < 2
            || self.policy.features % 2 != 0
        {
            return bad(
                "policy",
                format!("{:?}", self.policy),
                "widths >= 1, features even and >= 2",
            );
        }
        if self.n_demos == Some(0) {
            return bad("n_demos", "0".into(), "must be >= 1");
        }
        Ok(())
    }
}
