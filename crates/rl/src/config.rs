//! Run configuration: what a preset TOML file holds (see `configs/`).
//!
//! Every struct denies unknown keys (a typo is an error naming the key) and has `validate()`
//! returning a typed [`RlError::InvalidConfig`] naming the field.

use crate::dqn::DqnConfig;
use crate::error::{Result, RlError};
use crate::gpq::GpqConfig;
pub use gprl_envs::NormalizeConfig;

/// Which agent a run trains, with its hyperparameters (`[agent]` table, `type = "..."`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum AgentConfig {
    /// Uniform random policy (no fields).
    Random,
    /// DQN (SB3 semantics).
    Dqn(DqnConfig),
    /// GP-Q / GP-SARSA (Algorithm 3.1).
    Gpq(GpqConfig),
}

impl AgentConfig {
    /// Validate the agent's hyperparameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            AgentConfig::Random => Ok(()),
            AgentConfig::Dqn(c) => c.validate(),
            AgentConfig::Gpq(c) => c.validate(),
        }
    }
}

/// Periodic greedy-free evaluation during training, to measure the wall time to solve.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolveCheck {
    /// Evaluate every this many training episodes.
    pub every_episodes: u64,
    /// Episodes per check.
    pub episodes: usize,
    /// Solved when the check's mean return is at least this (CartPole 475, Lunar 200).
    pub threshold: f64,
    /// Stop the run once solved.
    #[serde(default)]
    pub stop_when_solved: bool,
    /// Keep checking for the whole run and, at its end, restore the policy of the check with the
    /// best mean return (Stable-Baselines3's `EvalCallback` `best_model`): the final evaluation
    /// then runs on that policy. A GP-Q policy on LunarLander can drift after it first lands
    /// (notes/lunarsvgp.md: 191.7 at 150 k steps, 126.5 at 200 k).
    #[serde(default)]
    pub keep_best: bool,
}

/// One training run: environment, budget, seed, normalisation and agent.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Preset / run name.
    pub name: String,
    /// Environment name for `gprl_envs::make` (or `"Chain-v0"`, the test chain).
    pub env: String,
    /// Master seed; every component derives its own stream from it.
    #[serde(default)]
    pub seed: u64,
    /// Training episodes (thesis: 1000 CartPole, 3000 Lunar Lander).
    pub episodes: u64,
    /// Optional cap on training env steps (the run ends at whichever comes first).
    #[serde(default)]
    pub max_steps: Option<u64>,
    /// Evaluation episodes after training (thesis: 30).
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// Running observation normalisation (absent = raw observations).
    #[serde(default)]
    pub normalize: Option<NormalizeConfig>,
    /// Optional periodic evaluation (time to solve).
    #[serde(default)]
    pub solve_check: Option<SolveCheck>,
    /// The agent.
    pub agent: AgentConfig,
}

fn default_eval_episodes() -> usize {
    30
}

impl RunConfig {
    /// Parse a TOML document (unknown keys are errors) and validate it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let cfg: RunConfig =
            toml::from_str(text).map_err(|e| RlError::ConfigParse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// As TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| RlError::ConfigParse(e.to_string()))
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if self.name.trim().is_empty() {
            return Err(RlError::invalid("name", "\"\"", "must not be empty"));
        }
        if self.episodes == 0 {
            return Err(RlError::invalid("episodes", self.episodes, "must be >= 1"));
        }
        if self.max_steps == Some(0) {
            return Err(RlError::invalid("max_steps", 0, "must be >= 1 when given"));
        }
        if let Some(n) = &self.normalize {
            if !(n.clip > 0.0) {
                return Err(RlError::invalid("normalize.clip", n.clip, "must be > 0"));
            }
            if !(n.epsilon >= 0.0) {
                return Err(RlError::invalid(
                    "normalize.epsilon",
                    n.epsilon,
                    "must be >= 0",
                ));
            }
        }
        if let Some(s) = &self.solve_check {
            if s.every_episodes == 0 || s.episodes == 0 {
                return Err(RlError::invalid(
                    "solve_check.every_episodes / episodes",
                    0,
                    "must be >= 1",
                ));
            }
        }
        if let (Some(_), AgentConfig::Dqn(d)) = (&self.normalize, &self.agent) {
            if d.normalize.is_some() {
                return Err(RlError::invalid(
                    "normalize",
                    "set twice",
                    "use either the run's [normalize] or agent.normalize, not both",
                ));
            }
        }
        self.agent.validate()
    }

    /// Short agent label as in the thesis tables (`"GP-Q (SVGP)"`, `"DQN (MLP)"`, ...).
    pub fn agent_label(&self) -> String {
        match &self.agent {
            AgentConfig::Random => "RANDOM".into(),
            AgentConfig::Dqn(d) if d.net_arch.is_empty() => "DQN (Linear)".into(),
            AgentConfig::Dqn(_) => "DQN (MLP)".into(),
            AgentConfig::Gpq(g) => g.label(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "t"
env = "CartPole-v1"
episodes = 10
[agent]
type = "dqn"
learning_rate = 1e-3
"#;

    #[test]
    fn parses_and_defaults() {
        let c = RunConfig::from_toml(BASE).unwrap();
        assert_eq!(c.eval_episodes, 30);
        match c.agent {
            AgentConfig::Dqn(d) => {
                assert_eq!(d.learning_rate, 1e-3);
                assert_eq!(d.batch_size, 32);
            }
            _ => panic!("wrong agent"),
        }
    }

    #[test]
    fn unknown_keys_are_errors() {
        let e = RunConfig::from_toml(&BASE.replace("learning_rate", "learnin_rate")).unwrap_err();
        assert!(
            matches!(e, RlError::ConfigParse(ref m) if m.contains("learnin_rate")),
            "{e}"
        );
        let e = RunConfig::from_toml(&format!("bogus = 1\n{BASE}")).unwrap_err();
        assert!(
            matches!(e, RlError::ConfigParse(ref m) if m.contains("bogus")),
            "{e}"
        );
        let e = RunConfig::from_toml(&BASE.replace("\"dqn\"", "\"dqnn\"")).unwrap_err();
        assert!(matches!(e, RlError::ConfigParse(_)), "{e}");
    }

    #[test]
    fn out_of_range_values_are_typed_errors() {
        let e = RunConfig::from_toml(&BASE.replace("1e-3", "-1.0")).unwrap_err();
        assert!(
            matches!(e, RlError::InvalidConfig { ref field, .. } if field == "dqn.learning_rate"),
            "{e}"
        );
        let e = RunConfig::from_toml(&BASE.replace("episodes = 10", "episodes = 0")).unwrap_err();
        assert!(
            matches!(e, RlError::InvalidConfig { ref field, .. } if field == "episodes"),
            "{e}"
        );
        let e = RunConfig::from_toml(&format!("{BASE}gamma = 1.5\n")).unwrap_err();
        assert!(
            matches!(e, RlError::InvalidConfig { ref field, .. } if field == "dqn.gamma"),
            "{e}"
        );
    }

    #[test]
    fn round_trips_through_toml() {
        let c = RunConfig::from_toml(BASE).unwrap();
        let c2 = RunConfig::from_toml(&c.to_toml().unwrap()).unwrap();
        assert_eq!(c, c2);
    }
}
