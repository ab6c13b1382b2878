//! The `Agent` trait and the records that flow between an agent and the runner.

use crate::error::Result;
use gprl_envs::{Action, Obs};
use std::collections::BTreeMap;

/// Whether the agent is training (behaviour policy, learning) or being evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Behaviour policy with exploration; transitions are learned from.
    Explore,
    /// Evaluation policy (per agent: Thompson sampling for GP-Q as in the thesis, ε = final ε for
    /// DQN as in the thesis); nothing is learned.
    Evaluate,
}

/// One environment transition (obs are already normalised by the runner when normalisation is on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// State the action was taken in.
    pub obs: Obs,
    /// Action taken.
    pub action: Action,
    /// Reward received.
    pub reward: f64,
    /// Next state (for a final step: the true last observation, never the next episode's first).
    pub next_obs: Obs,
    /// The MDP terminated: no bootstrapping from `next_obs`.
    pub terminated: bool,
    /// The episode was truncated (time limit): bootstrap from `next_obs`.
    pub truncated: bool,
}

impl Transition {
    /// The episode ended at this step (terminated or truncated).
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// Named scalars reported by an update (loss, ELBO, ε, ...); empty when nothing was trained.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    /// Whether parameters changed in this update.
    pub updated: bool,
    /// Named values, e.g. `"loss"`, `"neg_elbo"`, `"epsilon"`.
    pub values: BTreeMap<String, f64>,
}

impl Metrics {
    /// Empty metrics (no update happened).
    pub fn none() -> Self {
        Self::default()
    }
    /// Add a value.
    pub fn with(mut self, key: &str, v: f64) -> Self {
        self.values.insert(key.to_string(), v);
        self
    }
    /// Value by name.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.values.get(key).copied()
    }
}

/// A value-based (or random) RL agent, driven by the runner:
/// `act` → env step → `observe` → `update` on every step.
///
/// Agents decide themselves when `update` trains (DQN: `train_freq`; GP-Q: every `batch_size`
/// steps), so the runner's loop is the same for all of them.
pub trait Agent: Send {
    /// Display name, e.g. `"GP-Q (SVGP)"`.
    fn name(&self) -> String;
    /// Choose an action for `obs`.
    fn act(&mut self, obs: &Obs, mode: Mode) -> Result<Action>;
    /// Record a transition (training only).
    fn observe(&mut self, t: &Transition) -> Result<()>;
    /// Learn if it is time to; returns what happened.
    fn update(&mut self) -> Result<Metrics>;
    /// Called by the runner at the end of each training episode with its return (early stopping).
    fn end_episode(&mut self, _episode_return: f64) {}
    /// Serialise the learned state (weights, GP parameters, schedules, step counters).
    fn save(&self) -> Result<serde_json::Value>;
    /// Restore what [`Agent::save`] wrote into an agent built from the same config.
    fn load(&mut self, state: &serde_json::Value) -> Result<()>;
    /// The whole training state — what [`Agent::save`] writes plus what only training needs
    /// (the replay buffer, the random streams) — so that a run checkpointed between episodes
    /// resumes bit for bit ([`crate::runner::ResumePoint`]); `None` for an agent that cannot.
    fn save_training(&self) -> Result<Option<serde_json::Value>> {
        Ok(None)
    }
    /// Whether [`Agent::save_training`] returns a state (checked before a resumable run starts,
    /// without serialising anything).
    fn can_resume(&self) -> bool {
        false
    }
    /// Restore what [`Agent::save_training`] wrote into an agent built from the same config.
    fn load_training(&mut self, _state: &serde_json::Value) -> Result<()> {
        Err(crate::error::RlError::Checkpoint(format!(
            "{} cannot resume training from a checkpoint",
            self.name()
        )))
    }
    /// Q-value posterior (mean, variance) per action at `obs`, for plots (figure B.5); `None` for
    /// agents without one. DQN returns its point estimates with variance 0.
    fn q_values(&self, _obs: &Obs) -> Result<Option<Vec<(f64, f64)>>> {
        Ok(None)
    }
}

/// Number of discrete actions of a space, or a typed error for a `Box` space.
pub fn discrete_n(space: &gprl_envs::Space, agent: &str) -> Result<usize> {
    match space {
        gprl_envs::Space::Discrete { n } if *n > 0 => Ok(*n),
        other => Err(crate::RlError::UnsupportedSpace {
            agent: agent.to_string(),
            what: format!("{other:?}"),
        }),
    }
}
