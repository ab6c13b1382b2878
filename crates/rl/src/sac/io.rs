//! SAC checkpoints: the networks, the target critics, every optimiser's state, log α, the step
//! counters and gSDE's current behaviour matrix, as JSON (`checkpoint.json` of a run folder).
//! As for DQN, the replay buffer and the random streams are not in `checkpoint.json`: a reloaded
//! agent acts and evaluates exactly as the saved one. The training state of a resumable run
//! ([`crate::agent::Agent::save_training`]) adds them, so that training continues bit for bit.

use super::agent::{ActorAdam, Sac};
use super::config::SacConfig;
use super::critic::Critics;
use super::policy::Actor;
use crate::buffer::ContinuousBufferState;
use crate::error::{Result, RlError};
use gprl_nn::Adam;
use rand_chacha::ChaCha8Rng;

#[derive(serde::Serialize, serde::Deserialize)]
struct SacState {
    agent: String,
    config: SacConfig,
    actor: Actor,
    critics: Critics,
    actor_adam: ActorAdam,
    critic_adams: Vec<Adam>,
    log_ent_coef: f32,
    ent_coef_adam: Option<Adam>,
    num_timesteps: u64,
    n_updates: u64,
    acts: u64,
    explore_matrix: Vec<f32>,
}

/// What [`Sac::save_training_state`] adds to the checkpoint: the replay buffer, both random
/// streams and the fresh-step flag.
#[derive(serde::Serialize, serde::Deserialize)]
struct SacTrainingState {
    agent: serde_json::Value,
    buffer: ContinuousBufferState,
    act_rng: ChaCha8Rng,
    train_rng: ChaCha8Rng,
    fresh_step: bool,
}

impl Sac {
    pub(super) fn save_training_state(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(SacTrainingState {
            agent: self.save_state()?,
            buffer: self.buffer.to_state(),
            act_rng: self.act_rng.clone(),
            train_rng: self.train_rng.clone(),
            fresh_step: self.fresh_step,
        })?)
    }

    pub(super) fn load_training_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: SacTrainingState = serde_json::from_value(state.clone())?;
        // The buffer first: it checks its shape without changing anything on an error.
        self.buffer.load_state(&s.buffer)?;
        self.load_state(&s.agent)?;
        self.act_rng = s.act_rng;
        self.train_rng = s.train_rng;
        self.fresh_step = s.fresh_step;
        Ok(())
    }

    pub(super) fn save_state(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(SacState {
            agent: "sac".into(),
            config: self.cfg.clone(),
            actor: self.actor.clone(),
            critics: self.critics.clone(),
            actor_adam: self.actor_adam.clone(),
            critic_adams: self.critic_adams.clone(),
            log_ent_coef: self.log_alpha,
            ent_coef_adam: self.alpha_adam.clone(),
            num_timesteps: self.num_timesteps,
            n_updates: self.n_updates,
            acts: self.acts,
            explore_matrix: self.explore_w.clone(),
        })?)
    }

    pub(super) fn load_state(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: SacState = serde_json::from_value(state.clone())?;
        let bad = |why: &str| Err(RlError::Checkpoint(format!("SAC checkpoint {why}")));
        if s.agent != "sac" {
            return bad(&format!("is of agent {:?}", s.agent));
        }
        if !self.actor.same_shape(&s.actor) || !self.critics.same_shape(&s.critics) {
            return bad("does not match this agent's networks");
        }
        let adam_fits = |a: &Adam, n: usize| a.len() == n;
        if !adam_fits(&s.actor_adam.trunk, s.actor.trunk.num_params())
            || !adam_fits(&s.actor_adam.head, s.actor.head.num_params())
            || !adam_fits(&s.actor_adam.log_std, s.actor.log_std.len())
            || s.critic_adams.len() != s.critics.nets.len()
            || s.critic_adams
                .iter()
                .zip(&s.critics.nets)
                .any(|(a, n)| !adam_fits(a, n.num_params()))
            || s.ent_coef_adam.is_some() != self.alpha_adam.is_some()
            || s.ent_coef_adam.as_ref().is_some_and(|a| a.len() != 1)
            || s.explore_matrix.len() != s.actor.log_std.len()
        {
            return bad("has optimiser or noise state of the wrong shape or kind");
        }
        let finite = s
            .actor
            .trunk
            .params
            .iter()
            .chain(&s.actor.head.params)
            .chain(&s.actor.log_std)
            .all(|v| v.is_finite())
            && s.log_ent_coef.is_finite();
        if !finite {
            return bad("holds non-finite actor weights");
        }
        self.actor = s.actor;
        self.critics = s.critics;
        self.actor_adam = s.actor_adam;
        self.critic_adams = s.critic_adams;
        self.log_alpha = s.log_ent_coef;
        self.alpha_adam = s.ent_coef_adam;
        self.num_timesteps = s.num_timesteps;
        self.n_updates = s.n_updates;
        self.acts = s.acts;
        self.explore_w = s.explore_matrix;
        Ok(())
    }
}
