//! Configuration of the deep model-based loop ([`crate::run::run_mbrl`]).

use gprl_control::mpc::PlanConfig;
use serde::{Deserialize, Serialize};

use crate::error::{MbrlError, Result};

/// How each model-based episode turns the fitted posterior into a planning model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Strategy {
    /// Posterior sampling RL (Osband et al. 2013): one posterior function sample
    /// ([`gprl_models::DynamicsModel::sample`]) drawn at the start of the episode and planned on
    /// for the whole episode (consistent across control steps).
    Psrl,
    /// K-sample PSRL: `k` posterior samples drawn at the start of the episode; the planning
    /// objective of an action sequence is its mean return over the `k` sampled models
    /// ([`crate::planning::KSampleDynamics`]). `k = 1` is [`Strategy::Psrl`], bit for bit.
    KPsrl {
        /// Posterior samples per episode (≥ 1).
        k: usize,
    },
    /// Certainty equivalence: plan on the posterior mean model
    /// ([`gprl_models::DynamicsModel::mean_model`]).
    Mean,
    /// Posterior sampling active learning: plan to maximise the model's predictive uncertainty
    /// along the trajectory ([`crate::planning::PsalDynamics`]), plus `reward_weight` times the
    /// known reward.
    Psal {
        /// The per-step uncertainty measure.
        #[serde(default)]
        objective: PsalObjective,
        /// Weight of the task reward in the planning objective (default 0: pure exploration).
        #[serde(default)]
        reward_weight: f64,
    },
}

impl Strategy {
    /// Short name (`"psrl"`, `"k-psrl"`, `"mean"`, `"psal"`).
    pub fn name(&self) -> &'static str {
        match self {
            Strategy::Psrl => "psrl",
            Strategy::KPsrl { .. } => "k-psrl",
            Strategy::Mean => "mean",
            Strategy::Psal { .. } => "psal",
        }
    }
}

/// The per-step uncertainty PSAL maximises, from the predictive covariance `Σ(s, a)` of
/// [`gprl_models::DynamicsModel::predict`] (aleatoric noise `σ²` included) along the mean-model
/// trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PsalObjective {
    /// `½ (log det Σ(s, a) − Σ_i log σ_i²)`: the information gain about the model from observing
    /// `s'` at `(s, a)` under a Gaussian predictive (`½ log det(I + Σ_epi / σ²)` for isotropic
    /// noise), summed over steps (each step's gain ignores the others'). The default.
    #[default]
    LogDet,
    /// `tr Σ(s, a) − Σ_i σ_i²`: the epistemic variance, summed over output dimensions.
    Trace,
}

/// Configuration of [`crate::run::run_mbrl`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MbrlConfig {
    /// Model-based episodes (after the random ones).
    pub episodes: usize,
    /// Steps per episode (the plant may end an episode earlier).
    pub episode_steps: usize,
    /// How the planning model is built from the posterior.
    pub strategy: Strategy,
    /// The MPC planner (its `env`, `episodes`, `seed`, `max_steps` and `initial_states` fields
    /// are not used: the loop sets the plant, the episodes and the seeds).
    pub planner: PlanConfig,
    /// Episodes of uniformly random actions before the first model (default 1, as MC-PILCO
    /// counts them; they are not counted in [`crate::run::MbrlRun::episodes_to_solve`]). With 0
    /// the first model-based episode plans on the unfitted model (a prior, e.g. a simulator's),
    /// which must then answer `sample` / `mean_model` / `predict` without a fit.
    #[serde(default = "MbrlConfig::d_random")]
    pub random_episodes: usize,
    /// Refit the model every this many model-based episodes (default 1: every episode; the
    /// first model-based episode always fits).
    #[serde(default = "MbrlConfig::d_refit")]
    pub refit_every: usize,
    /// Seed of everything: plant resets (`seed + episode`), model fits, posterior samples,
    /// random actions and the planners.
    #[serde(default)]
    pub seed: u64,
}

impl MbrlConfig {
    fn d_random() -> usize {
        1
    }
    fn d_refit() -> usize {
        1
    }

    /// `episodes` model-based episodes of `episode_steps` with `strategy` and `planner`, one
    /// random episode, refit every episode, seed 0.
    pub fn new(
        episodes: usize,
        episode_steps: usize,
        strategy: Strategy,
        planner: PlanConfig,
    ) -> Self {
        Self {
            episodes,
            episode_steps,
            strategy,
            planner,
            random_episodes: 1,
            refit_every: 1,
            seed: 0,
        }
    }

    /// Total episodes, random ones included.
    pub fn total_episodes(&self) -> usize {
        self.random_episodes + self.episodes
    }

    /// Range checks (and the planner's own).
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value: String, reason| {
            Err(MbrlError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if self.episodes == 0 {
            return bad("episodes", "0".into(), "must be at least 1");
        }
        if self.episode_steps == 0 {
            return bad("episode_steps", "0".into(), "must be at least 1");
        }
        if self.refit_every == 0 {
            return bad("refit_every", "0".into(), "must be at least 1");
        }
        match &self.strategy {
            Strategy::KPsrl { k: 0 } => return bad("strategy.k", "0".into(), "must be at least 1"),
            Strategy::KPsrl { k } if *k > 4096 => {
                return bad("strategy.k", k.to_string(), "at most 4096 samples")
            }
            Strategy::Psal { reward_weight, .. } if !reward_weight.is_finite() => {
                return bad(
                    "strategy.reward_weight",
                    reward_weight.to_string(),
                    "must be finite",
                )
            }
            _ => {}
        }
        gprl_control::seed_sequence(
            "episodes (seeds seed, seed + 1, …)",
            self.seed,
            self.total_episodes(),
        )?;
        self.planner.validate()?;
        Ok(())
    }
}
