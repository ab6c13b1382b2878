//! Run files: what a preset TOML file holds (see `configs/`). A [`RunConfig`] is the training
//! loop's [`TrainConfig`] (environment, budget, seed, normalisation, solve checks) plus the run's
//! name, its evaluation length and its `[agent]` table, which the [`crate::registry`] turns into
//! an agent.
//!
//! Every struct denies unknown keys (a typo is an error naming the key) and has `validate()`
//! returning a typed error naming the field.

use crate::error::{ExpError, Result};
pub use crate::registry::AgentConfig;
pub use gprl_rl::config::{NormalizeConfig, SolveCheck, TrainConfig};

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

/// serde ignores the extra keys of an internally tagged *unit* variant (`exploration = { type =
/// "thompson", beta = 2 }` parses as plain Thompson sampling); refuse them here, naming the key.
fn refuse_fields_of_unit_variants(raw: &toml::Value) -> Result<()> {
    let Some(agent) = raw.get("agent") else {
        return Ok(());
    };
    if let Some(t) = agent.get("exploration").and_then(toml::Value::as_table) {
        if t.get("type").and_then(toml::Value::as_str) == Some("thompson") {
            if let Some(k) = t.keys().find(|k| *k != "type") {
                return Err(ExpError::ConfigParse(format!(
                    "unknown field `{k}` in agent.exploration: type = \"thompson\" takes no other keys"
                )));
            }
        }
    }
    Ok(())
}

fn default_eval_episodes() -> usize {
    30
}

impl RunConfig {
    /// Parse a TOML document (unknown keys are errors) and validate it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let raw: toml::Value =
            toml::from_str(text).map_err(|e| ExpError::ConfigParse(e.to_string()))?;
        refuse_fields_of_unit_variants(&raw)?;
        let cfg: RunConfig = raw
            .try_into()
            .map_err(|e: toml::de::Error| ExpError::ConfigParse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// As TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| ExpError::ConfigParse(e.to_string()))
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if self.name.trim().is_empty() {
            return Err(ExpError::invalid("name", "\"\"", "must not be empty"));
        }
        self.train_config().validate()?;
        gprl_rl::config::check_eval_episodes("eval_episodes", self.eval_episodes)?;
        if let (Some(_), AgentConfig::Dqn(d)) = (&self.normalize, &self.agent) {
            if d.normalize.is_some() {
                return Err(ExpError::invalid(
                    "normalize",
                    "set twice",
                    "use either the run's [normalize] or agent.normalize, not both",
                ));
            }
        }
        if let (Some(m), AgentConfig::Sac(s)) = (self.max_steps, &self.agent) {
            if m < s.total_timesteps {
                return Err(ExpError::invalid(
                    "max_steps",
                    m,
                    format!(
                        "is below agent.total_timesteps = {}: SAC's learning-rate schedule and \
                         last update follow total_timesteps (SB3's learn(total_timesteps)), so a \
                         smaller cap would cut the run short of its own schedule; set \
                         agent.total_timesteps to it too (`gprl train --max-steps` does)",
                        s.total_timesteps
                    ),
                ));
            }
        }
        self.agent.validate()
    }

    /// Cap the run at `steps` env steps: `max_steps`, and for an agent with a training horizon
    /// of its own (SAC's `total_timesteps`) that horizon too, so that its schedule ends where
    /// the run does (`gprl train --max-steps`, the suites' budgets).
    pub fn set_max_steps(&mut self, steps: u64) {
        self.max_steps = Some(steps);
        if let AgentConfig::Sac(s) = &mut self.agent {
            s.total_timesteps = steps;
        }
    }

    /// The training loop's part of the run.
    pub fn train_config(&self) -> TrainConfig {
        TrainConfig {
            env: self.env.clone(),
            seed: self.seed,
            episodes: self.episodes,
            max_steps: self.max_steps,
            normalize: self.normalize.clone(),
            solve_check: self.solve_check.clone(),
        }
    }

    /// Short agent label as in the thesis tables (`"GP-Q (SVGP)"`, `"DQN (MLP)"`, ...).
    pub fn agent_label(&self) -> String {
        self.agent.label()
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
    fn a_sac_step_cap_moves_its_horizon_or_is_refused() {
        const SAC: &str = r#"
name = "s"
env = "Pendulum-v1"
episodes = 100
max_steps = 20000
[agent]
type = "sac"
total_timesteps = 20000
"#;
        let mut c = RunConfig::from_toml(SAC).unwrap();
        c.max_steps = Some(5_000);
        let e = c.validate().unwrap_err();
        assert_eq!(e.invalid_field(), Some("max_steps"), "{e}");
        assert!(e.to_string().contains("total_timesteps"), "{e}");
        c.set_max_steps(5_000);
        c.validate().unwrap();
        match &c.agent {
            AgentConfig::Sac(s) => assert_eq!(s.total_timesteps, 5_000),
            _ => unreachable!(),
        }
        // a cap above the horizon changes nothing SAC uses
        c.max_steps = Some(9_000);
        c.validate().unwrap();
    }

    #[test]
    fn unit_variants_take_no_fields() {
        let head = "name = \"t\"\nenv = \"CartPole-v1\"\nepisodes = 10\n[agent]\n";
        let text =
            format!("{head}type = \"gpq\"\nexploration = {{ type = \"thompson\", beta = 2.0 }}\n");
        let err = RunConfig::from_toml(&text).unwrap_err();
        assert!(err.to_string().contains("`beta`"), "{err}");
        let err =
            RunConfig::from_toml(&format!("{head}type = \"random\"\nlr = 0.1\n")).unwrap_err();
        assert!(err.to_string().contains("lr"), "{err}");
        RunConfig::from_toml(&format!("{head}type = \"random\"\n")).unwrap();
    }

    #[test]
    fn unknown_keys_are_errors() {
        let e = RunConfig::from_toml(&BASE.replace("learning_rate", "learnin_rate")).unwrap_err();
        assert!(
            matches!(e, ExpError::ConfigParse(ref m) if m.contains("learnin_rate")),
            "{e}"
        );
        let e = RunConfig::from_toml(&format!("bogus = 1\n{BASE}")).unwrap_err();
        assert!(
            matches!(e, ExpError::ConfigParse(ref m) if m.contains("bogus")),
            "{e}"
        );
        let e = RunConfig::from_toml(&BASE.replace("\"dqn\"", "\"dqnn\"")).unwrap_err();
        assert!(matches!(e, ExpError::ConfigParse(_)), "{e}");
    }

    #[test]
    fn out_of_range_values_are_typed_errors() {
        let e = RunConfig::from_toml(&BASE.replace("1e-3", "-1.0")).unwrap_err();
        assert_eq!(e.invalid_field(), Some("dqn.learning_rate"), "{e}");
        let e = RunConfig::from_toml(&BASE.replace("episodes = 10", "episodes = 0")).unwrap_err();
        assert_eq!(e.invalid_field(), Some("episodes"), "{e}");
        let e = RunConfig::from_toml(&format!("{BASE}gamma = 1.5\n")).unwrap_err();
        assert_eq!(e.invalid_field(), Some("dqn.gamma"), "{e}");
    }

    #[test]
    fn round_trips_through_toml() {
        let c = RunConfig::from_toml(BASE).unwrap();
        let c2 = RunConfig::from_toml(&c.to_toml().unwrap()).unwrap();
        assert_eq!(c, c2);
    }

    const GPQ: &str = r#"
name = "t"
env = "CartPole-v1"
episodes = 10
[agent]
type = "gpq"
algorithm = "sarsa"
batch_size = 64
[agent.model]
kind = "dgp"
hidden_layers = 1
"#;

    #[test]
    fn gpq_model_keys_live_in_the_model_table() {
        let c = RunConfig::from_toml(GPQ).unwrap();
        assert_eq!(c.agent_label(), "GP-SARSA (DGP)");
        // the layout before [agent.model]: a model key at the [agent] level names the key
        let old = GPQ.replace("batch_size = 64", "batch_size = 64\nhidden_layers = 3");
        let e = RunConfig::from_toml(&old).unwrap_err();
        assert!(
            matches!(e, ExpError::ConfigParse(ref m) if m.contains("hidden_layers")),
            "{e}"
        );
        let old = GPQ.replace("batch_size = 64", "batch_size = 64\nmodel = \"svgp\"");
        let e = RunConfig::from_toml(&old).unwrap_err();
        assert!(
            matches!(e, ExpError::ConfigParse(ref m) if m.contains("[agent.model]")),
            "{e}"
        );
        // a key of another model, and a DGP without hidden layers
        let e =
            RunConfig::from_toml(&GPQ.replace("kind = \"dgp\"", "kind = \"exact\"")).unwrap_err();
        assert!(
            matches!(e, ExpError::ConfigParse(ref m) if m.contains("hidden_layers")),
            "{e}"
        );
        let e = RunConfig::from_toml(&GPQ.replace("hidden_layers = 1", "")).unwrap_err();
        assert_eq!(e.invalid_field(), Some("gpq.model.hidden_layers"), "{e}");
    }
}
