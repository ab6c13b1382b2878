//! Acting with a learned model outside the learning loop: [`ModelPolicy`] plans every action
//! by MPC (the control crate's [`Planner`], warm-started at the first step of an episode and
//! shifted from step to step, as the loop's episodes do) on one function of a fitted model — its
//! posterior mean (certainty equivalence, the loop's `mean` strategy) or one posterior sample
//! (Thompson / PSRL) — with the known reward. An episode of `ModelPolicy` on the mean model from
//! seed `s` is the loop's `mean`-strategy episode from seed `s` on that model.

use gprl_control::dynamics::{Reward, RewardFn, VectorDynamics};
use gprl_control::mpc::{PlanConfig, Planner};
use gprl_models::{BoxedStateModel, DynamicsModel};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{MbrlError, Result};

/// Which function of the model the policy plans on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyModel {
    /// The posterior mean function.
    Mean,
    /// One posterior function sample drawn with this seed (kept for every episode).
    Sample(u64),
}

/// MPC on a fitted model. See the module docs.
pub struct ModelPolicy<R: RewardFn> {
    model: BoxedStateModel,
    reward: R,
    planner_cfg: PlanConfig,
    low: Vec<f64>,
    high: Vec<f64>,
    dt: f64,
    episode_steps: usize,
    seed: u64,
    planner: Option<Planner>,
    t: usize,
}

impl<R: RewardFn> ModelPolicy<R> {
    /// A policy planning with `planner_cfg` on `which` function of `model` for episodes of
    /// `episode_steps` steps of `dt` (the horizon never runs past the episode's end), actions in
    /// `[low, high]`. `seed` seeds the planner's first episode ([`ModelPolicy::reset`] another).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &dyn DynamicsModel,
        which: PolicyModel,
        reward: R,
        planner_cfg: PlanConfig,
        low: Vec<f64>,
        high: Vec<f64>,
        dt: f64,
        episode_steps: usize,
        seed: u64,
    ) -> Result<Self> {
        if low.len() != model.action_dim() || high.len() != model.action_dim() {
            return Err(MbrlError::InvalidConfig {
                field: "action bounds",
                value: format!("{} / {} entries", low.len(), high.len()),
                reason: "one bound per action entry",
            });
        }
        if episode_steps == 0 {
            return Err(MbrlError::InvalidConfig {
                field: "episode_steps",
                value: "0".into(),
                reason: "an episode has at least one step",
            });
        }
        let f = match which {
            PolicyModel::Mean => model.mean_model()?,
            PolicyModel::Sample(s) => model.sample(&mut ChaCha8Rng::seed_from_u64(s))?,
        };
        Ok(Self {
            model: f,
            reward,
            planner_cfg,
            low,
            high,
            dt,
            episode_steps,
            seed,
            planner: None,
            t: 0,
        })
    }

    /// Start a new episode whose planner is seeded by `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.planner = None;
        self.t = 0;
    }

    /// Steps acted in this episode.
    pub fn steps(&self) -> usize {
        self.t
    }

    /// The action at `state` (the planner's first action after its iterations at this step).
    pub fn act(&mut self, state: &[f64]) -> Result<Vec<f64>> {
        if state.len() != self.model.state_dim() || state.iter().any(|v| !v.is_finite()) {
            return Err(MbrlError::InvalidConfig {
                field: "state",
                value: format!("{state:?}"),
                reason: "expected the model's state size, all entries finite",
            });
        }
        let left = self.episode_steps.saturating_sub(self.t).max(1);
        let d = VectorDynamics::new(
            self.model.as_ref(),
            Reward::Known(&self.reward),
            &self.low,
            &self.high,
            self.dt,
            state.to_vec(),
        )?
        .with_steps_left(left);
        let planner = match &mut self.planner {
            Some(p) => p,
            slot => {
                let mut p = Planner::new(&self.planner_cfg, &d, self.seed)?;
                p.warm_start(&d)?;
                slot.insert(p)
            }
        };
        let (a, _) = planner.step(&d)?;
        self.t += 1;
        Ok(a)
    }
}
