//! What the training loop needs to know about a run: its environment, budget, seed,
//! observation normalisation and periodic solve checks ([`TrainConfig`]). The agent is built by
//! the caller and handed to [`crate::runner::train`]; run files (TOML with an `[agent]` table)
//! and the registry of agents live above this crate, in `gprl-experiments`.

use crate::error::{Result, RlError};
pub use gprl_envs::NormalizeConfig;

/// Periodic evaluation during training, to measure the wall time to solve (and optionally keep
/// the best checked policy).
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
    /// (191.7 at 150 k steps, 126.5 at 200 k in one measured run; docs/design/gpq.md).
    #[serde(default)]
    pub keep_best: bool,
    /// Keep checking for the whole run (a learning curve of checks, its best and its percentiles)
    /// without restoring the best policy; without it (and without `keep_best`) the checks end at
    /// the first solve. Written to a run file only when set, so that the files (and the plan ids
    /// hashed from them) of runs without it are unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_checking: bool,
}

impl SolveCheck {
    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if self.every_episodes == 0 || self.episodes == 0 {
            return Err(RlError::invalid(
                "solve_check.every_episodes / episodes",
                0,
                "must be >= 1",
            ));
        }
        check_eval_episodes("solve_check.episodes", self.episodes)
    }
}

/// [`RlError::TooLarge`] when an evaluation of `episodes` episodes would keep more returns and
/// lengths (16 bytes an episode) than [`gprl_gp::MEMORY_LIMIT_BYTES`]; `what` names the option.
pub fn check_eval_episodes(what: &str, episodes: usize) -> Result<()> {
    RlError::check_bytes(
        || format!("an evaluation of {what} = {episodes} episodes"),
        16.0 * episodes as f64,
    )
}

/// The training loop's view of a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Environment name for `gprl_envs::make` (or `"Chain-v0"`, the test chain).
    pub env: String,
    /// Master seed; every component derives its own stream from it
    /// ([`crate::seeding::derive_seed`]).
    #[serde(default)]
    pub seed: u64,
    /// Training episodes (thesis: 1000 CartPole, 3000 Lunar Lander).
    pub episodes: u64,
    /// Optional cap on training env steps (the run ends at whichever comes first).
    #[serde(default)]
    pub max_steps: Option<u64>,
    /// Running observation normalisation (absent = raw observations).
    #[serde(default)]
    pub normalize: Option<NormalizeConfig>,
    /// Optional periodic evaluation (time to solve).
    #[serde(default)]
    pub solve_check: Option<SolveCheck>,
}

impl TrainConfig {
    /// A run of `episodes` episodes on `env` with seed `seed`, raw observations, no checks.
    pub fn new(env: &str, seed: u64, episodes: u64) -> Self {
        TrainConfig {
            env: env.to_string(),
            seed,
            episodes,
            max_steps: None,
            normalize: None,
            solve_check: None,
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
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
            s.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_values_are_typed_errors() {
        let mut c = TrainConfig::new("CartPole-v1", 0, 0);
        let e = c.validate().unwrap_err();
        assert!(
            matches!(e, RlError::InvalidConfig { ref field, .. } if field == "episodes"),
            "{e}"
        );
        c.episodes = 3;
        c.max_steps = Some(0);
        assert!(c.validate().is_err());
        c.max_steps = None;
        c.solve_check = Some(SolveCheck {
            every_episodes: 0,
            episodes: 1,
            threshold: 1.0,
            stop_when_solved: false,
            keep_best: false,
            keep_checking: false,
        });
        assert!(c.validate().is_err());
        c.solve_check = None;
        assert!(c.validate().is_ok());
    }
}
