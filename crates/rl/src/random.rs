//! The uniform random policy: the baseline of every table (thesis section 3.5.2).

use crate::agent::{discrete_n, Agent, Metrics, Mode, Transition};
use crate::error::Result;
use gprl_envs::{Action, Obs, Space};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Picks a uniformly random action (discrete spaces) every step; learns nothing.
pub struct RandomAgent {
    n_actions: usize,
    rng: ChaCha8Rng,
}

impl RandomAgent {
    /// New random agent for a discrete action space.
    pub fn new(action_space: &Space, seed: u64) -> Result<Self> {
        Ok(Self {
            n_actions: discrete_n(action_space, "random")?,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }
}

impl Agent for RandomAgent {
    fn name(&self) -> String {
        "RANDOM".into()
    }
    fn act(&mut self, _obs: &Obs, _mode: Mode) -> Result<Action> {
        Ok(Action::Discrete(self.rng.random_range(0..self.n_actions)))
    }
    fn observe(&mut self, _t: &Transition) -> Result<()> {
        Ok(())
    }
    fn update(&mut self) -> Result<Metrics> {
        Ok(Metrics::none())
    }
    fn save(&self) -> Result<serde_json::Value> {
        Ok(serde_json::json!({ "agent": "random", "n_actions": self.n_actions }))
    }
    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        // Nothing to restore, but a checkpoint of another agent kind is refused, not ignored.
        let tag = state.get("agent").and_then(|a| a.as_str());
        let n = state.get("n_actions").and_then(|n| n.as_u64());
        if tag != Some("random") || n != Some(self.n_actions as u64) {
            return Err(crate::error::RlError::Checkpoint(format!(
                "not a random-agent checkpoint for {} actions (agent = {})",
                self.n_actions,
                tag.unwrap_or("(missing)")
            )));
        }
        Ok(())
    }
}
