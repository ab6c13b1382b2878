//! The uniform random policy: the baseline of every table (thesis section 3.5.2).

use crate::agent::{discrete_n, Agent, Metrics, Mode, Transition};
use crate::error::Result;
use gprl_envs::{Action, Obs, Space};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Picks a uniformly random action every step (a discrete space's actions, or a point of a
/// bounded `Box`, Gymnasium's `space.sample()` distribution); learns nothing.
pub struct RandomAgent {
    space: Space,
    rng: ChaCha8Rng,
}

impl RandomAgent {
    /// New random agent for a discrete space or a `Box` space.
    pub fn new(action_space: &Space, seed: u64) -> Result<Self> {
        if let Space::Discrete { .. } = action_space {
            discrete_n(action_space, "random")?;
        }
        Ok(Self {
            space: action_space.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// `n_actions` (discrete) or `action_dim` (`Box`): what a checkpoint records.
    fn shape(&self) -> (&'static str, usize) {
        match &self.space {
            Space::Discrete { n } => ("n_actions", *n),
            Space::Box { low, .. } => ("action_dim", low.len()),
        }
    }
}

impl Agent for RandomAgent {
    fn name(&self) -> String {
        "RANDOM".into()
    }
    fn act(&mut self, _obs: &Obs, _mode: Mode) -> Result<Action> {
        Ok(match &self.space {
            // The same draw as before Box spaces were supported (same streams, same tables).
            Space::Discrete { n } => Action::Discrete(self.rng.random_range(0..*n)),
            other => other.sample(&mut self.rng),
        })
    }
    fn observe(&mut self, _t: &Transition) -> Result<()> {
        Ok(())
    }
    fn update(&mut self) -> Result<Metrics> {
        Ok(Metrics::none())
    }
    fn save(&self) -> Result<serde_json::Value> {
        let (key, n) = self.shape();
        let mut v = serde_json::json!({ "agent": "random" });
        v[key] = n.into();
        Ok(v)
    }
    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        // Nothing to restore, but a checkpoint of another agent kind is refused, not ignored.
        let (key, want) = self.shape();
        let tag = state.get("agent").and_then(|a| a.as_str());
        let n = state.get(key).and_then(|n| n.as_u64());
        if tag != Some("random") || n != Some(want as u64) {
            return Err(crate::error::RlError::Checkpoint(format!(
                "not a random-agent checkpoint for {key} = {want} (agent = {})",
                tag.unwrap_or("(missing)")
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_actions_are_uniform_inside_the_bounds_and_checkpoints_name_the_shape() {
        let space = Space::Box {
            low: vec![-2.0, 0.0],
            high: vec![2.0, 1.0],
        };
        let mut a = RandomAgent::new(&space, 0).unwrap();
        let obs = Obs::from([0.0]);
        let mut mean = [0.0; 2];
        for _ in 0..4000 {
            let act = a.act(&obs, Mode::Explore).unwrap();
            assert!(space.contains(&act));
            let Action::Continuous(v) = act else { panic!() };
            mean[0] += v[0] / 4000.0;
            mean[1] += v[1] / 4000.0;
        }
        assert!(
            mean[0].abs() < 0.1 && (mean[1] - 0.5).abs() < 0.03,
            "{mean:?}"
        );
        let state = a.save().unwrap();
        assert_eq!(state["action_dim"], 2);
        a.load(&state).unwrap();
        let mut d = RandomAgent::new(&Space::Discrete { n: 2 }, 0).unwrap();
        assert!(d.load(&state).is_err());
    }
}
