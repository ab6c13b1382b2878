//! Continuous imitation runs (`gprl imitate --method …`, `gprl.agents.imitate` in Python): the
//! options of one run, checked against the demonstrations and the environment, become an ordinary
//! [`RunConfig`] with an [`AgentConfig::Imitation`] agent, so they train, resume, evaluate and
//! reload through the same run-folder code as every other agent. One builder for the CLI and the
//! Python package.

use std::path::PathBuf;

use gprl_imitation::continuous::{ImitationConfig, Method};
use gprl_imitation::demos::Demonstrations;
use gprl_imitation::ImitationError;

use crate::config::{AgentConfig, RunConfig};
use crate::error::{ExpError, Result};

/// One continuous imitation run; `None` fields keep [`ImitationConfig::new`]'s defaults (the
/// reference's hyperparameters).
#[derive(Clone, Debug, PartialEq)]
pub struct ImitationRun {
    /// `csil`, `bc` or `iqlearn`.
    pub method: String,
    /// The demonstrations' environment (a Box action space).
    pub env: String,
    /// The demonstration file (`gprl demos record`).
    pub demos: PathBuf,
    /// Use only the first N demonstrated episodes (default: all).
    pub n_demos: Option<usize>,
    /// Run seed.
    pub seed: u64,
    /// Online env steps (BC records at most 1 000 steps of its behaviour).
    pub steps: u64,
    /// BC pretraining steps.
    pub bc_steps: Option<usize>,
    /// Env steps before the first online update.
    pub learning_starts: Option<u64>,
    /// CSIL's negative reward (minimum-time tasks).
    pub negative_reward: bool,
    /// Fixed entropy coefficient β of the online phase.
    pub ent_coef: Option<f64>,
    /// Actor Adam learning rate of the online phase.
    pub actor_lr: Option<f64>,
    /// CSIL's reward refinement SGD learning rate (0 keeps π_R = π_BC).
    pub reward_lr: Option<f64>,
}

impl ImitationRun {
    /// A run of `method` on `env` from `demos` with every default (30 000 online steps).
    pub fn new(method: &str, env: &str, demos: impl Into<PathBuf>, seed: u64) -> Self {
        Self {
            method: method.to_string(),
            env: env.to_string(),
            demos: demos.into(),
            n_demos: None,
            seed,
            steps: 30_000,
            bc_steps: None,
            learning_starts: None,
            negative_reward: false,
            ent_coef: None,
            actor_lr: None,
            reward_lr: None,
        }
    }

    /// Read and check the demonstrations against the environment (dimensions, action bounds,
    /// `n_demos`), then build and validate the run file.
    pub fn run_config(&self) -> Result<RunConfig> {
        let method = Method::parse(&self.method)?;
        let d = Demonstrations::read(&self.demos)?;
        let e = gprl_envs::make(&self.env)?;
        let (low, high) = match e.action_space() {
            gprl_envs::Space::Box { low, high } => (low, high),
            _ => {
                return Err(ExpError::invalid(
                    "env",
                    &self.env,
                    "has discrete actions; continuous imitation needs a Box action space",
                ))
            }
        };
        d.check_env(&self.env, e.observation_space().dim(), &low, &high)
            .map_err(|why| ImitationError::Demos {
                path: self.demos.display().to_string(),
                why,
            })?;
        if let Some(n) = self.n_demos {
            if n == 0 || n > d.episodes.len() {
                return Err(ExpError::invalid(
                    "n_demos",
                    n,
                    format!(
                        "the file holds {} episodes (1..={} allowed)",
                        d.episodes.len(),
                        d.episodes.len()
                    ),
                ));
            }
        }
        let mut cfg = ImitationConfig::new(method, &self.demos.display().to_string());
        cfg.n_demos = self.n_demos;
        cfg.negative_reward = self.negative_reward;
        if let Some(s) = self.bc_steps {
            cfg.bc.steps = s;
        }
        if let Some(s) = self.learning_starts {
            cfg.learning_starts = s;
        }
        if let Some(v) = self.ent_coef {
            cfg.ent_coef = v;
        }
        if let Some(v) = self.actor_lr {
            cfg.actor_lr = v;
        }
        if let Some(v) = self.reward_lr {
            cfg.reward_lr = v;
        }
        // BC learns nothing online: at most 1 000 env steps record its behaviour.
        let steps = if method == Method::Bc {
            self.steps.clamp(1, 1_000)
        } else {
            self.steps.max(1)
        };
        let name = format!(
            "{}-{}",
            self.env.to_lowercase().split('-').next().unwrap_or("env"),
            method.name()
        );
        let run = RunConfig {
            name,
            env: self.env.clone(),
            seed: self.seed,
            episodes: steps,
            max_steps: Some(steps),
            eval_episodes: 10,
            normalize: None,
            solve_check: None,
            agent: AgentConfig::Imitation(cfg),
        };
        run.validate()?;
        Ok(run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_method_env_and_missing_file_are_errors() {
        let mut r = ImitationRun::new("gail", "Pendulum-v1", "/nonexistent/demos.json", 0);
        assert!(r.run_config().unwrap_err().to_string().contains("gail"));
        r.method = "csil".into();
        let e = r.run_config().unwrap_err().to_string();
        assert!(e.contains("/nonexistent/demos.json"), "{e}");
    }
}
