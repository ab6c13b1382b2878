//! Model-based run files: a plant, a dynamics model, the loop's settings.

use gprl_mbrl::MbrlConfig;
use gprl_models::sim::Plant;
use gprl_models::ModelSpec;
use serde::{Deserialize, Serialize};

use crate::error::{ExpError, Result};

/// The plants of the model-based experiments (`gprl_models::sim::Plant`).
pub const PLANTS: [&str; 3] = ["pendulum-swingup", "cartpole-swingup", "qube-swingup"];

/// One model-based run (`gprl mbrl`): the "real" plant, the model, and the PSRL loop's settings
/// (`[mbrl]`: episodes, steps, strategy, `[mbrl.planner]`; its `seed` is replaced by the run's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MbrlRunConfig {
    /// Preset / run name.
    pub name: String,
    /// The plant: `pendulum-swingup`, `cartpole-swingup` (MC-PILCO's cart-pole) or
    /// `qube-swingup` (the Quanser Qube-Servo 2 Furuta pendulum).
    pub plant: String,
    /// Whether the real plant has the effects its simulator lacks (Coulomb friction, the
    /// actuator dead zone; default true).
    #[serde(default = "yes")]
    pub unmodelled_effects: bool,
    /// Master seed.
    #[serde(default)]
    pub seed: u64,
    /// Held-out transitions for the model error and calibration: this many short episodes of
    /// random actions from random states of the real plant (default 10 of 20 steps).
    #[serde(default = "d_held_out")]
    pub held_out_episodes: usize,
    /// Start from this model file (`gprl-dynamics/1`, e.g. a run folder's `model.json`) instead
    /// of an unfitted model: the first model-based episode plans on it when no random episode
    /// came first (`random_episodes = 0`), and every refit starts the model's fit as usual. It must
    /// be for this plant and of this `[model]` type.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_model: Option<std::path::PathBuf>,
    /// The dynamics model (`type = "sim2gp" | "sim2gp-nlm" | "nlm" | "gp" | "ensemble" |
    /// "nominal"`; `sim2gp-nlm` with an `[model.fsvi]` table is the FSVI residual, whose empty
    /// measurement box is set to the plant's).
    pub model: ModelSpec,
    /// The loop.
    pub mbrl: MbrlConfig,
}

fn yes() -> bool {
    true
}

fn d_held_out() -> usize {
    10
}

/// Steps of each held-out episode.
pub const HELD_OUT_STEPS: usize = 20;

impl MbrlRunConfig {
    /// Parse a TOML document (unknown keys are errors) and validate it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let cfg: Self = toml::from_str(text).map_err(|e| ExpError::ConfigParse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Model-based preset `name` (`gprl presets` lists them), parsed and validated; a name
    /// ending in `.toml` is read as a run file instead.
    pub fn from_preset(name: &str) -> Result<Self> {
        if name.ends_with(".toml") {
            let text = std::fs::read_to_string(name)
                .map_err(|e| ExpError::io(std::path::Path::new(name), e))?;
            return Self::from_toml(&text);
        }
        Self::from_toml(crate::presets::mbrl_preset(name)?)
    }

    /// As TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| ExpError::ConfigParse(e.to_string()))
    }

    /// Check the plant name, the model's and the loop's settings.
    pub fn validate(&self) -> Result<()> {
        make_plant(&self.plant, self.unmodelled_effects)?;
        self.model.validate()?;
        self.mbrl.validate()?;
        if self.held_out_episodes > 10_000 {
            return Err(ExpError::InvalidConfig {
                field: "held_out_episodes".into(),
                value: self.held_out_episodes.to_string(),
                why: "must be at most 10000".into(),
            });
        }
        Ok(())
    }
}

/// The plant called `name`, with or without its unmodelled effects.
pub fn make_plant(name: &str, unmodelled_effects: bool) -> Result<Plant> {
    let plant = match name {
        "pendulum-swingup" => Plant::pendulum_swingup(),
        "cartpole-swingup" => Plant::cartpole_swingup(),
        "qube-swingup" => Plant::furuta_swingup(),
        other => {
            return Err(ExpError::InvalidConfig {
                field: "plant".into(),
                value: other.to_string(),
                why: "must be pendulum-swingup, cartpole-swingup or qube-swingup".into(),
            })
        }
    };
    Ok(if unmodelled_effects {
        plant
    } else {
        plant.without_unmodelled_effects()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::{describe, list_mbrl_presets};

    #[test]
    fn every_mbrl_preset_parses_validates_and_is_named_after_its_file() {
        for name in list_mbrl_presets() {
            let cfg = MbrlRunConfig::from_preset(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(cfg.name, name);
            assert!(
                !describe(name).unwrap().is_empty(),
                "{name} has no description line"
            );
            assert!(PLANTS.contains(&cfg.plant.as_str()));
            let again = MbrlRunConfig::from_toml(&cfg.to_toml().unwrap())
                .unwrap_or_else(|e| panic!("{name}: re-parse: {e}"));
            assert_eq!(again, cfg, "{name}");
        }
        assert!(MbrlRunConfig::from_preset("no-such-preset").is_err());
    }

    #[test]
    fn unknown_keys_and_plants_are_refused() {
        let text = crate::presets::mbrl_preset("cartpole-swingup-sim2gp").unwrap();
        let typo = text.replace("episodes = 5", "episodez = 5");
        assert!(MbrlRunConfig::from_toml(&typo).is_err());
        let plant = text.replace("plant = \"cartpole-swingup\"", "plant = \"moon\"");
        assert!(MbrlRunConfig::from_toml(&plant).is_err());
        let model = text.replace("type = \"sim2gp\"", "type = \"sim2gp\"\nmax_iterz = 3");
        assert!(MbrlRunConfig::from_toml(&model).is_err());
    }
}
