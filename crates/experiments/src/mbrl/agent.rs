//! A trained model-based agent from its run folder: the run file (`config.toml`) names the plant
//! and the planner, `model.json` holds the model that planned the run's last episode; the agent
//! acts by MPC on that model's mean (or one posterior sample) with the plant's known reward
//! ([`gprl_mbrl::ModelPolicy`]), and can run whole episodes on the "real" plant.

use std::path::Path;
use std::sync::Arc;

use gprl_envs::{Action, Env, Space, Vector};
use gprl_mbrl::{ModelPolicy, PolicyModel};
use gprl_models::file::load_model;
use gprl_models::sim::{Plant, Simulator, TaskReward};
use gprl_models::DynamicsModel;
use serde::{Deserialize, Serialize};

use super::config::{make_plant, MbrlRunConfig};
use crate::error::{ExpError, Result};

/// One episode of a reloaded agent on the real plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentEpisode {
    /// The reset seed.
    pub seed: u64,
    /// Undiscounted return.
    pub episode_return: f64,
    /// Steps.
    pub length: usize,
    /// Whether the plant's solve rule holds for the episode's states.
    pub solved: bool,
    /// States `[length + 1][d_s]`.
    pub states: Vec<Vec<f64>>,
    /// Actions `[length][d_a]`.
    pub actions: Vec<Vec<f64>>,
}

/// A model-based agent reloaded from its run folder. See the module docs.
pub struct MbrlAgent {
    /// The run file.
    pub config: MbrlRunConfig,
    plant: Plant,
    model: Box<dyn DynamicsModel>,
    policy: ModelPolicy<TaskReward>,
    low: Vec<f64>,
    high: Vec<f64>,
}

impl MbrlAgent {
    /// Load the run folder `dir` (`config.toml` and `model.json`), planning on `which` function
    /// of the model. A model file for another plant is an error.
    pub fn load(dir: &Path, which: PolicyModel) -> Result<Self> {
        let cfg_path = dir.join("config.toml");
        let text = std::fs::read_to_string(&cfg_path).map_err(|e| ExpError::io(&cfg_path, e))?;
        let config = MbrlRunConfig::from_toml(&text)?;
        let plant = make_plant(&config.plant, config.unmodelled_effects)?;
        let sim: Arc<dyn Simulator> = Arc::new(plant.nominal_simulator().clone());
        let model_path = dir.join("model.json");
        if !model_path.is_file() {
            return Err(ExpError::RunDir {
                path: dir.display().to_string(),
                why: "has no model.json (not a model-based run folder, or an older one)".into(),
            });
        }
        let (_, model) = load_model(&model_path, sim.clone())?;
        let Space::Box { low, high } = plant.action_space() else {
            return Err(ExpError::invalid(
                "plant",
                &config.plant,
                "has no Box action space",
            ));
        };
        let steps = config
            .mbrl
            .episode_steps
            .min(plant.max_episode_steps().unwrap_or(usize::MAX));
        let policy = ModelPolicy::new(
            model.as_ref(),
            which,
            *plant.task(),
            config.mbrl.planner.clone(),
            low.clone(),
            high.clone(),
            sim.dt(),
            steps,
            config.seed,
        )?;
        Ok(Self {
            config,
            plant,
            model,
            policy,
            low,
            high,
        })
    }

    /// The fitted model.
    pub fn model(&self) -> &dyn DynamicsModel {
        self.model.as_ref()
    }

    /// Action bounds `(low, high)`.
    pub fn action_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }

    /// State dimension.
    pub fn state_dim(&self) -> usize {
        self.model.state_dim()
    }

    /// Start a new episode (the planner seeded by `seed`).
    pub fn reset(&mut self, seed: u64) {
        self.policy.reset(seed);
    }

    /// The action at `state` (the plant's state: angles in radians, as the run's states).
    pub fn act(&mut self, state: &[f64]) -> Result<Vec<f64>> {
        Ok(self.policy.act(state)?)
    }

    /// One episode on the run's real plant from reset seed `seed` (the planner seeded alike).
    pub fn run_episode(&mut self, seed: u64) -> Result<AgentEpisode> {
        self.policy.reset(seed);
        self.plant.reset(Some(seed))?;
        let mut states = vec![self.plant.state()];
        let mut actions = Vec::new();
        let mut ret = 0.0;
        let steps = self
            .config
            .mbrl
            .episode_steps
            .min(self.plant.max_episode_steps().unwrap_or(usize::MAX));
        for _ in 0..steps {
            let a = self.policy.act(&self.plant.state())?;
            let step = self
                .plant
                .step(&Action::Continuous(Vector::from_slice(&a)?))?;
            ret += step.reward;
            states.push(self.plant.state());
            actions.push(a);
            if step.terminated || step.truncated {
                break;
            }
        }
        let flat: Vec<f64> = states.iter().flatten().copied().collect();
        Ok(AgentEpisode {
            seed,
            episode_return: ret,
            length: actions.len(),
            solved: self.plant.solved(&flat)?,
            states,
            actions,
        })
    }
}
