//! The SAC agent: acting (warm-up, squashed-Gaussian or gSDE exploration, the mode in
//! evaluation), storing transitions with rescaled actions, and deciding when to train (SB3's
//! `OffPolicyAlgorithm.collect_rollouts` / `learn` / `_sample_action`).

use super::config::{EntCoef, SacConfig};
use super::critic::Critics;
use super::losses::{NoTerms, SoftTerms};
use super::nn_err;
use super::policy::Actor;
use super::step::Workspace;
use crate::agent::{Agent, Metrics, Mode, Transition};
use crate::buffer::ContinuousReplayBuffer;
use crate::error::{Result, RlError};
use crate::seeding::derive_seed;
use gprl_envs::{Action, Obs, Space, Vector};
use gprl_nn::{Adam, SquashedSample, StateDependentNoise};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The actor's optimiser (one torch `Adam` over all its parameters is elementwise the same as
/// one per parameter group, with the same step count).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct ActorAdam {
    pub(super) trunk: Adam,
    pub(super) head: Adam,
    pub(super) log_std: Adam,
}

/// Soft actor-critic with Stable-Baselines3's semantics (see the [module docs](super)).
pub struct Sac {
    pub(super) cfg: SacConfig,
    pub(super) low: Vec<f64>,
    pub(super) high: Vec<f64>,
    pub(super) actor: Actor,
    pub(super) critics: Critics,
    pub(super) actor_adam: ActorAdam,
    pub(super) critic_adams: Vec<Adam>,
    /// log α (learned α only; for a fixed α, `ln α`).
    pub(super) log_alpha: f32,
    pub(super) alpha_adam: Option<Adam>,
    pub(super) fixed_alpha: f32,
    pub(super) target_entropy: f32,
    pub(super) buffer: ContinuousReplayBuffer,
    pub(super) act_rng: ChaCha8Rng,
    pub(super) train_rng: ChaCha8Rng,
    pub(super) num_timesteps: u64,
    pub(super) n_updates: u64,
    /// Explore-mode actions taken (gSDE's rollout clock).
    pub(super) acts: u64,
    /// gSDE's behaviour noise matrix `W` (`[k, d]`).
    pub(super) explore_w: Vec<f32>,
    pub(super) fresh_step: bool,
    pub(super) terms: Box<dyn SoftTerms>,
    pub(super) ws: Workspace,
    scratch: SquashedSample,
}

/// The bounds of a bounded `Box` action space, or a typed error.
fn box_bounds(space: &Space) -> Result<(Vec<f64>, Vec<f64>)> {
    match space {
        Space::Box { low, high }
            if !low.is_empty()
                && low.len() == high.len()
                && low
                    .iter()
                    .zip(high)
                    .all(|(l, h)| l.is_finite() && h.is_finite() && l < h) =>
        {
            Ok((low.clone(), high.clone()))
        }
        other => Err(RlError::UnsupportedSpace {
            agent: "sac".into(),
            what: format!("{other:?} (needs a bounded Box)"),
        }),
    }
}

impl Sac {
    /// A new agent for `obs_dim`-dimensional observations and a bounded `Box` action space.
    /// The run seed's streams: `"init"` (weights), `"act"` (warm-up and exploration noise),
    /// `"train"` (minibatches and the training noise).
    pub fn new(cfg: SacConfig, obs_dim: usize, action_space: &Space, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let (low, high) = box_bounds(action_space)?;
        let d = low.len();
        let mut init = ChaCha8Rng::seed_from_u64(derive_seed(seed, "init"));
        let sde = cfg.use_sde.then_some(cfg.log_std_init);
        let actor = Actor::new(obs_dim, d, &cfg.net_arch, sde, &mut init)?;
        let critics = Critics::new(obs_dim, d, &cfg.net_arch, cfg.n_critics, &mut init)?;
        let lr = cfg.learning_rate.initial() as f32;
        let actor_adam = ActorAdam {
            trunk: Adam::new(actor.trunk.num_params(), lr),
            head: Adam::new(actor.head.num_params(), lr),
            log_std: Adam::new(actor.log_std.len(), lr),
        };
        let critic_adams = critics
            .nets
            .iter()
            .map(|n| Adam::new(n.num_params(), lr))
            .collect();
        let (log_alpha, alpha_adam, fixed_alpha) = match cfg.ent_coef {
            EntCoef::Auto { initial } => ((initial as f32).ln(), Some(Adam::new(1, lr)), 0.0),
            EntCoef::Fixed(a) => ((a as f32).ln(), None, a as f32),
        };
        let target_entropy = cfg.target_entropy.unwrap_or(-(d as f64)) as f32;
        let buffer = ContinuousReplayBuffer::new(cfg.buffer_size, obs_dim, d);
        let explore_w = vec![0.0; actor.log_std.len()];
        Ok(Self {
            low,
            high,
            actor,
            critics,
            actor_adam,
            critic_adams,
            log_alpha,
            alpha_adam,
            fixed_alpha,
            target_entropy,
            buffer,
            act_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "act")),
            train_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "train")),
            num_timesteps: 0,
            n_updates: 0,
            acts: 0,
            explore_w,
            fresh_step: false,
            terms: Box::new(NoTerms),
            ws: Workspace::default(),
            scratch: SquashedSample::default(),
            cfg,
        })
    }

    /// The same agent with extra loss terms (see [`SoftTerms`]).
    pub fn with_terms(mut self, terms: Box<dyn SoftTerms>) -> Self {
        self.terms = terms;
        self
    }

    /// The config.
    pub fn config(&self) -> &SacConfig {
        &self.cfg
    }
    /// The actor.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }
    /// The actor, mutable (to load weights from elsewhere, e.g. a parity fixture).
    pub fn actor_mut(&mut self) -> &mut Actor {
        &mut self.actor
    }
    /// The critics and their targets.
    pub fn critics(&self) -> &Critics {
        &self.critics
    }
    /// The critics and their targets, mutable.
    pub fn critics_mut(&mut self) -> &mut Critics {
        &mut self.critics
    }
    /// The current α (`e^{log α}` when learned).
    pub fn ent_coef(&self) -> f32 {
        if self.alpha_adam.is_some() {
            self.log_alpha.exp()
        } else {
            self.fixed_alpha
        }
    }
    /// log α (learned α).
    pub fn log_ent_coef(&self) -> f32 {
        self.log_alpha
    }
    /// Set log α (learned α; e.g. from a fixture).
    pub fn set_log_ent_coef(&mut self, v: f32) {
        self.log_alpha = v;
    }
    /// The target entropy (−dim(actions) unless configured).
    pub fn target_entropy(&self) -> f32 {
        self.target_entropy
    }
    /// Env steps counted for learning.
    pub fn num_timesteps(&self) -> u64 {
        self.num_timesteps
    }
    /// Gradient steps taken.
    pub fn n_updates(&self) -> u64 {
        self.n_updates
    }
    /// gSDE's current behaviour noise matrix `W` (`[k, d]`; empty without gSDE).
    pub fn exploration_matrix(&self) -> &[f32] {
        &self.explore_w
    }
    /// Transitions in the replay buffer.
    pub fn buffer_len(&self) -> usize {
        self.buffer.len()
    }
    /// Set every optimiser's learning rate (SB3 `_update_learning_rate`).
    pub fn set_learning_rate(&mut self, lr: f32) {
        self.actor_adam.trunk.lr = lr;
        self.actor_adam.head.lr = lr;
        self.actor_adam.log_std.lr = lr;
        for a in &mut self.critic_adams {
            a.lr = lr;
        }
        if let Some(a) = self.alpha_adam.as_mut() {
            a.lr = lr;
        }
    }

    /// `[−1, 1]` → the env's bounds (SB3 `unscale_action`), clamped against rounding.
    fn unscale(&self, a: &[f32]) -> Result<Action> {
        let v: Vec<f64> = a
            .iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(x, (l, h))| (l + 0.5 * (*x as f64 + 1.0) * (h - l)).clamp(*l, *h))
            .collect();
        Ok(Action::Continuous(Vector::from_slice(&v)?))
    }

    /// The env's bounds → `[−1, 1]` (SB3 `scale_action`, what the buffer stores).
    fn scale(&self, a: &[f64]) -> Vec<f32> {
        a.iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(x, (l, h))| (2.0 * ((x - l) / (h - l)) - 1.0) as f32)
            .collect()
    }

    fn check_obs(&self, obs: &Obs, what: &'static str) -> Result<Vec<f32>> {
        if obs.len() != self.actor.obs_dim() {
            return Err(RlError::ShapeMismatch {
                what,
                expected: self.actor.obs_dim(),
                got: obs.len(),
            });
        }
        if obs.iter().any(|x| !x.is_finite()) {
            return Err(RlError::NonFinite { what: what.into() });
        }
        Ok(obs.iter().map(|v| *v as f32).collect())
    }

    /// Draw gSDE's behaviour noise matrix `W = e^L ⊙ E` (SB3 `actor.reset_noise()`).
    fn resample_explore_matrix(&mut self) -> Result<()> {
        let e: Vec<f32> = (0..self.actor.log_std.len())
            .map(|_| self.act_rng.sample::<f32, _>(StandardNormal))
            .collect();
        StateDependentNoise::exploration_matrix(&self.actor.log_std, &e, &mut self.explore_w)
            .map_err(nn_err)
    }
}

impl Agent for Sac {
    fn name(&self) -> String {
        if self.cfg.use_sde {
            "SAC (gSDE)".into()
        } else {
            "SAC".into()
        }
    }

    fn act(&mut self, obs: &Obs, mode: Mode) -> Result<Action> {
        let x = self.check_obs(obs, "sac observation")?;
        let a = match mode {
            Mode::Evaluate => self.actor.mode(&x)?,
            Mode::Explore => {
                if self.cfg.use_sde {
                    // A new noise matrix at the start of every rollout and, with
                    // sde_sample_freq > 0, every sde_sample_freq steps within one.
                    let pos = self.acts % self.cfg.train_freq;
                    let freq = self.cfg.sde_sample_freq;
                    if pos == 0 || (freq > 0 && pos % freq as u64 == 0) {
                        self.resample_explore_matrix()?;
                    }
                }
                self.acts += 1;
                let warm = self.num_timesteps < self.cfg.learning_starts
                    && !(self.cfg.use_sde && self.cfg.use_sde_at_warmup);
                if warm {
                    (0..self.actor.act_dim())
                        .map(|_| self.act_rng.random_range(-1.0f32..=1.0))
                        .collect()
                } else if self.cfg.use_sde {
                    self.actor.explore(&x, &self.explore_w, &mut self.scratch)?
                } else {
                    let noise: Vec<f32> = (0..self.actor.act_dim())
                        .map(|_| self.act_rng.sample::<f32, _>(StandardNormal))
                        .collect();
                    self.actor.explore(&x, &noise, &mut self.scratch)?
                }
            }
        };
        self.unscale(&a)
    }

    fn observe(&mut self, t: &Transition) -> Result<()> {
        self.fresh_step = false;
        if self.num_timesteps >= self.cfg.learning_budget() {
            return Ok(()); // learning budget spent
        }
        let d = self.actor.act_dim();
        let a = match &t.action {
            Action::Continuous(v) if v.len() == d && v.iter().all(|x| x.is_finite()) => {
                self.scale(v)
            }
            other => {
                return Err(RlError::UnsupportedSpace {
                    agent: "sac".into(),
                    what: format!("action {other:?}"),
                })
            }
        };
        self.check_obs(&t.obs, "sac observation")?;
        self.check_obs(&t.next_obs, "sac next observation")?;
        if !t.reward.is_finite() {
            return Err(RlError::NonFinite {
                what: "sac reward".into(),
            });
        }
        self.buffer
            .push(&t.obs, &a, t.reward, &t.next_obs, t.terminated);
        self.num_timesteps += 1;
        self.fresh_step = true;
        Ok(())
    }

    fn update(&mut self) -> Result<Metrics> {
        let n = self.num_timesteps;
        if !std::mem::take(&mut self.fresh_step)
            || n % self.cfg.train_freq != 0
            || n <= self.cfg.learning_starts
            || n > self.cfg.learning_budget()
        {
            return Ok(Metrics::none());
        }
        let steps = self.cfg.steps_per_rollout();
        if steps == 0 || self.buffer.is_empty() {
            return Ok(Metrics::none());
        }
        let lr = self
            .cfg
            .learning_rate
            .value(1.0 - n as f64 / self.cfg.total_timesteps as f64);
        let stats = self.train(steps)?;
        let n = stats.len() as f64;
        let (mut critic, mut actor, mut alpha, mut alpha_loss) = (0.0, 0.0, 0.0, 0.0);
        for s in &stats {
            critic += s.critic_loss as f64 / n;
            actor += s.actor_loss as f64 / n;
            alpha += s.ent_coef as f64 / n;
            alpha_loss += s.ent_coef_loss.unwrap_or(0.0) as f64 / n;
        }
        let mut m = Metrics {
            updated: true,
            values: Default::default(),
        }
        .with("critic_loss", critic)
        .with("actor_loss", actor)
        .with("ent_coef", alpha)
        .with("learning_rate", lr)
        .with("n_updates", self.n_updates as f64);
        if self.alpha_adam.is_some() {
            m = m.with("ent_coef_loss", alpha_loss);
        }
        Ok(m)
    }

    fn save(&self) -> Result<serde_json::Value> {
        self.save_state()
    }

    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        self.load_state(state)
    }

    fn save_training(&self) -> Result<Option<serde_json::Value>> {
        self.save_training_state().map(Some)
    }

    fn can_resume(&self) -> bool {
        true
    }

    fn load_training(&mut self, state: &serde_json::Value) -> Result<()> {
        self.load_training_state(state)
    }
}
