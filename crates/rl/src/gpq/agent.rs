//! The GP-Q / GP-SARSA agent: its state, construction, the (state, action) encoding and the
//! [`Agent`] implementation, which hands each verb to its file — acting to `act.rs`, TD targets
//! to `targets.rs`, refits to `update.rs`, checkpoints to `io.rs`.

use super::config::{ActionEncoding, GpqConfig};
use super::dataset::{Dataset, Pending};
use super::models::QModel;
use crate::agent::{discrete_n, Agent, Metrics, Mode, Transition};
use crate::error::{Result, RlError};
use gprl_envs::{Action, Obs, Space};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Builds the models of a GP-Q agent (the GP crate's models plug in here):
/// `(config, input_dim, x, y, seed) -> model`, `x` row-major `[n, input_dim]` (the first refit's
/// data; empty when a checkpoint is about to be loaded into the model).
pub type ModelFactory =
    dyn Fn(&GpqConfig, usize, &[f64], &[f64], u64) -> Result<Box<dyn QModel>> + Send + Sync;

/// The GP-Q / GP-SARSA agent (thesis Algorithm 3.1; GP-SARSA after Engel et al. 2005): GP-Q with
/// [`super::Algorithm::Q`], GP-SARSA with [`super::Algorithm::Sarsa`].
pub struct GpqAgent {
    pub(super) cfg: GpqConfig,
    pub(super) obs_dim: usize,
    pub(super) n_actions: usize,
    /// One model (`index`, `one_hot`) or one per action (`per_action`); empty until the first refit.
    pub(super) models: Vec<Box<dyn QModel>>,
    /// The FIFO dataset (one ring per model).
    pub(super) data: Dataset,
    /// Transitions waiting for their TD target.
    pub(super) pending: Vec<Pending>,
    pub(super) rng: ChaCha8Rng,
    pub(super) seed: u64,
    pub(super) steps: u64,
    pub(super) since_refit: u64,
    pub(super) refits: u64,
    pub(super) lr: f64,
    pub(super) good_streak: u32,
    pub(super) frozen: bool,
    pub(super) last_neg_elbo: f64,
    pub(super) factory: Box<ModelFactory>,
}

impl GpqAgent {
    /// New agent for a discrete action space, its models built by
    /// [`super::models::build::build`].
    pub fn new(cfg: GpqConfig, obs_dim: usize, action_space: &Space, seed: u64) -> Result<Self> {
        Self::with_factory(
            cfg,
            obs_dim,
            action_space,
            seed,
            Box::new(super::models::build::from_config),
        )
    }

    /// New agent with a custom model factory `(cfg, input_dim, x, y, seed) -> model`.
    pub fn with_factory(
        cfg: GpqConfig,
        obs_dim: usize,
        action_space: &Space,
        seed: u64,
        factory: Box<ModelFactory>,
    ) -> Result<Self> {
        cfg.validate()?;
        let n_actions = discrete_n(action_space, "gpq")?;
        let n_models = if cfg.action_encoding == ActionEncoding::PerAction {
            n_actions
        } else {
            1
        };
        Ok(Self {
            lr: cfg.learning_rate,
            data: Dataset::new(n_models, cfg.budget),
            cfg,
            obs_dim,
            n_actions,
            models: Vec::new(),
            pending: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            seed,
            steps: 0,
            since_refit: 0,
            refits: 0,
            good_streak: 0,
            frozen: false,
            last_neg_elbo: f64::NAN,
            factory,
        })
    }

    /// The agent's configuration.
    pub fn config(&self) -> &GpqConfig {
        &self.cfg
    }

    /// GP input dimension.
    pub fn input_dim(&self) -> usize {
        match self.cfg.action_encoding {
            ActionEncoding::Index => self.obs_dim + 1,
            ActionEncoding::OneHot => self.obs_dim + self.n_actions,
            ActionEncoding::PerAction => self.obs_dim,
        }
    }

    /// Whether updates have stopped (early stop).
    pub fn frozen(&self) -> bool {
        self.frozen
    }

    /// Number of refits so far.
    pub fn refits(&self) -> u64 {
        self.refits
    }

    /// Dataset size (summed over models).
    pub fn dataset_len(&self) -> usize {
        self.data.len()
    }

    /// The seed of model `mi` (a stream of the agent's seed).
    pub(super) fn model_seed(&self, mi: usize) -> u64 {
        crate::seeding::derive_seed(self.seed, &format!("model{mi}"))
    }

    /// (model index, encoded input) of (s, a).
    pub(super) fn encode(&self, s: &[f64], a: usize) -> (usize, Vec<f64>) {
        let mut z = s.to_vec();
        match self.cfg.action_encoding {
            ActionEncoding::Index => {
                z.push(a as f64);
                (0, z)
            }
            ActionEncoding::OneHot => {
                z.extend((0..self.n_actions).map(|k| if k == a { 1.0 } else { 0.0 }));
                (0, z)
            }
            ActionEncoding::PerAction => (a, z),
        }
    }
}

impl Agent for GpqAgent {
    fn name(&self) -> String {
        self.cfg.label()
    }

    fn act(&mut self, obs: &Obs, mode: Mode) -> Result<Action> {
        if obs.len() != self.obs_dim {
            return Err(RlError::ShapeMismatch {
                what: "gpq observation",
                expected: self.obs_dim,
                got: obs.len(),
            });
        }
        Ok(Action::Discrete(self.choose(obs, mode)?))
    }

    fn observe(&mut self, t: &Transition) -> Result<()> {
        if self.frozen {
            return Ok(());
        }
        let a = match t.action {
            Action::Discrete(a) if a < self.n_actions => a,
            other => {
                return Err(RlError::UnsupportedSpace {
                    agent: "gpq".into(),
                    what: format!("action {other:?}"),
                })
            }
        };
        self.pending.push(Pending {
            obs: t.obs,
            action: a,
            reward: t.reward,
            next_obs: t.next_obs,
            terminated: t.terminated,
            next_action: None,
            truncated: t.truncated && !t.terminated,
        });
        self.steps += 1;
        self.since_refit += 1;
        Ok(())
    }

    fn update(&mut self) -> Result<Metrics> {
        self.update_if_due()
    }

    fn end_episode(&mut self, episode_return: f64) {
        self.early_stop_check(episode_return)
    }

    fn save(&self) -> Result<serde_json::Value> {
        self.save_state()
    }

    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        self.load_state(state)
    }

    fn q_values(&self, obs: &Obs) -> Result<Option<Vec<(f64, f64)>>> {
        Ok(Some(self.q_posterior(obs)?))
    }
}
