//! Deep Q-network with Stable-Baselines3 semantics (`stable_baselines3.DQN`, v2), read top to
//! bottom like CleanRL:
//!
//! * every env step (`observe`): store the transition (`done = terminated`, truncation
//!   bootstraps), `num_timesteps += 1`, every `target_update_interval` steps copy the online net
//!   to the target net (τ = 1), then ε = linear schedule(progress) (SB3's `_on_step`);
//! * acting: uniformly random while `num_timesteps < learning_starts`, else ε-greedy;
//! * every `train_freq` steps once `num_timesteps > learning_starts` (`update`): `gradient_steps`
//!   Adam steps (−1: as many as steps collected, i.e. `train_freq`) on minibatches sampled with
//!   replacement, Huber loss between Q(s, a) and r + γ (1 − done) max_a' Q_target(s', a'),
//!   gradient-norm clip `max_grad_norm`;
//! * learning stops at the end of the rollout in which `total_timesteps` is reached (SB3's
//!   `learn` loop collects whole `train_freq` rollouts while `num_timesteps < total_timesteps`,
//!   so CartPole's 5·10⁴ with `train_freq` 256 trains on 50 176 steps); after that the agent acts
//!   with the final ε, without learning (the thesis ran the
//!   RL-Zoo step budget, then the remaining episodes without training);
//! * evaluation (`Mode::Evaluate`) uses `eval_epsilon`: the presets set 0 (greedy, SB3's
//!   `evaluate_policy` / `EvalCallback` default `deterministic=True`); unset, it is the final ε
//!   (what the thesis did).
//!
//! Observation normalisation (`normalize`, SB3 `VecNormalize(norm_reward=False)` semantics): the
//! replay buffer stores **raw** observations and minibatches are normalised at sampling time
//! with the current running statistics (as SB3's `ReplayBuffer.sample(env=vec_normalize)`),
//! statistics are updated on every reset and step observation during training and frozen after.
//! Normalising at storage time instead (stale statistics for early transitions) measured much
//! worse on CartPole (evaluation 12 vs 125 at 5e4 steps, seed 0).
//!
//! The target network is fixed during one `train` call (as in SB3), so the targets of all its
//! minibatches are computed in one large batched forward pass — the same numbers, fewer calls.

use crate::agent::{discrete_n, Agent, Metrics, Mode, Transition};
use crate::buffer::{Batch, ReplayBuffer};
use crate::error::{Result, RlError};
use crate::exploration::LinearSchedule;
use gprl_envs::wrappers::RunningMeanStd;
use gprl_envs::{Action, NormalizeConfig, Obs, Space};
use gprl_nn::{clip_grad_norm, smooth_l1, Adam, Cache, Mlp, NnError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// DQN hyperparameters; defaults are Stable-Baselines3's, presets hold RL-Zoo's (Table D.1).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Adam learning rate (SB3 default 1e-4; Zoo CartPole 2.3e-3, Lunar 6.3e-4).
    pub learning_rate: f64,
    /// Replay capacity (default 1e6).
    pub buffer_size: usize,
    /// Steps of uniformly random actions before learning (default 100).
    pub learning_starts: u64,
    /// Minibatch size (default 32).
    pub batch_size: usize,
    /// Discount (default 0.99).
    pub gamma: f64,
    /// Train every this many env steps (default 4).
    pub train_freq: u64,
    /// Adam steps per training call; −1 = as many as env steps collected (default 1).
    pub gradient_steps: i64,
    /// Hard target update every this many env steps (default 10 000).
    pub target_update_interval: u64,
    /// Fraction of `total_timesteps` over which ε decays (default 0.1).
    pub exploration_fraction: f64,
    /// Initial ε (default 1.0).
    pub exploration_initial_eps: f64,
    /// Final ε (default 0.05).
    pub exploration_final_eps: f64,
    /// Gradient-norm clip (default 10).
    pub max_grad_norm: f64,
    /// Training step budget (ε schedule horizon; learning stops after it). Default 5e4.
    pub total_timesteps: u64,
    /// Hidden layer widths, ReLU (default [64, 64] as SB3; Zoo [256, 256]; [] = linear).
    pub net_arch: Vec<usize>,
    /// ε in evaluation; `None` = `exploration_final_eps` (what the thesis did).
    pub eval_epsilon: Option<f64>,
    /// Running observation normalisation inside the agent (SB3 `VecNormalize` semantics, see
    /// the module docs); `None` = raw observations. Do not combine with the run's `normalize`.
    pub normalize: Option<NormalizeConfig>,
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-4,
            buffer_size: 1_000_000,
            learning_starts: 100,
            batch_size: 32,
            gamma: 0.99,
            train_freq: 4,
            gradient_steps: 1,
            target_update_interval: 10_000,
            exploration_fraction: 0.1,
            exploration_initial_eps: 1.0,
            exploration_final_eps: 0.05,
            max_grad_norm: 10.0,
            total_timesteps: 50_000,
            net_arch: vec![64, 64],
            eval_epsilon: None,
            normalize: None,
        }
    }
}

impl DqnConfig {
    /// Estimated bytes of an agent's buffers for `obs_dim` observations and `n_actions`
    /// actions: the replay buffer (observation and next observation, action, reward, done per
    /// slot), five copies of the network's parameters (online, target, gradient, Adam's two
    /// moments) and a minibatch's activations through both networks, all f32.
    pub fn memory_bytes(&self, obs_dim: usize, n_actions: usize) -> f64 {
        let mut widths = vec![obs_dim as f64];
        widths.extend(self.net_arch.iter().map(|&w| w as f64));
        widths.push(n_actions as f64);
        let params: f64 = widths.windows(2).map(|w| (w[0] + 1.0) * w[1]).sum();
        let buffer = self.buffer_size as f64 * (2.0 * obs_dim as f64 + 3.0);
        let batch = 4.0 * self.batch_size as f64 * widths.iter().sum::<f64>();
        4.0 * (buffer + 5.0 * params + batch)
    }

    /// [`RlError::TooLarge`] when [`DqnConfig::memory_bytes`] exceeds
    /// [`gprl_gp::MEMORY_LIMIT_BYTES`] (checked before anything is allocated).
    pub fn check_size(&self, obs_dim: usize, n_actions: usize) -> Result<()> {
        RlError::check_bytes(
            || {
                format!(
                    "DQN with buffer_size = {}, net_arch = {:?} and batch_size = {} ({obs_dim} observations)",
                    self.buffer_size, self.net_arch, self.batch_size
                )
            },
            self.memory_bytes(obs_dim, n_actions),
        )
    }

    /// Check ranges; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("dqn.{n}");
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(RlError::invalid(
                f("learning_rate"),
                self.learning_rate,
                "must be > 0",
            ));
        }
        if self.buffer_size == 0 {
            return Err(RlError::invalid(
                f("buffer_size"),
                self.buffer_size,
                "must be >= 1",
            ));
        }
        if self.batch_size == 0 {
            return Err(RlError::invalid(
                f("batch_size"),
                self.batch_size,
                "must be >= 1",
            ));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(RlError::invalid(
                f("gamma"),
                self.gamma,
                "must be in [0, 1]",
            ));
        }
        if self.train_freq == 0 {
            return Err(RlError::invalid(
                f("train_freq"),
                self.train_freq,
                "must be >= 1",
            ));
        }
        if self.gradient_steps < -1 {
            return Err(RlError::invalid(
                f("gradient_steps"),
                self.gradient_steps,
                "must be >= -1",
            ));
        }
        if self.target_update_interval == 0 {
            return Err(RlError::invalid(
                f("target_update_interval"),
                self.target_update_interval,
                "must be >= 1",
            ));
        }
        if !(self.exploration_fraction > 0.0 && self.exploration_fraction <= 1.0) {
            return Err(RlError::invalid(
                f("exploration_fraction"),
                self.exploration_fraction,
                "must be in (0, 1]",
            ));
        }
        for (n, v) in [
            ("exploration_initial_eps", self.exploration_initial_eps),
            ("exploration_final_eps", self.exploration_final_eps),
            ("eval_epsilon", self.eval_epsilon.unwrap_or(0.0)),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(RlError::invalid(f(n), v, "must be in [0, 1]"));
            }
        }
        if !(self.max_grad_norm > 0.0) {
            return Err(RlError::invalid(
                f("max_grad_norm"),
                self.max_grad_norm,
                "must be > 0",
            ));
        }
        if self.total_timesteps == 0 {
            return Err(RlError::invalid(
                f("total_timesteps"),
                self.total_timesteps,
                "must be >= 1",
            ));
        }
        if let Some(n) = &self.normalize {
            if !(n.clip > 0.0) || !(n.epsilon >= 0.0) {
                return Err(RlError::invalid(
                    f("normalize.clip/epsilon"),
                    format!("{}/{}", n.clip, n.epsilon),
                    "clip must be > 0, epsilon >= 0",
                ));
            }
        }
        if self.net_arch.contains(&0) {
            return Err(RlError::invalid(
                f("net_arch"),
                format!("{:?}", self.net_arch),
                "widths must be >= 1",
            ));
        }
        Ok(())
    }
}

/// The DQN agent.
pub struct Dqn {
    cfg: DqnConfig,
    n_actions: usize,
    obs_dim: usize,
    q: Mlp,
    target: Mlp,
    adam: Adam,
    buffer: ReplayBuffer,
    rng: ChaCha8Rng,
    num_timesteps: u64,
    epsilon: f64,
    schedule: LinearSchedule,
    n_updates: u64,
    rms: Option<RunningMeanStd>,
    expect_reset: bool,
    /// The last `observe` counted a training step (so `update` may train on it at most once;
    /// after the learning budget `num_timesteps` stops, and must not retrain every step).
    fresh_step: bool,
    // scratch
    batch: Batch,
    cache: Cache,
    tcache: Cache,
    grad: Vec<f32>,
}

impl Dqn {
    /// New agent for a discrete action space and `obs_dim`-dimensional observations.
    pub fn new(cfg: DqnConfig, obs_dim: usize, action_space: &Space, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let n_actions = discrete_n(action_space, "dqn")?;
        cfg.check_size(obs_dim, n_actions)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let q = Mlp::new(obs_dim, &cfg.net_arch, n_actions, &mut rng).map_err(nn_err)?;
        let target = q.clone();
        let adam = Adam::new(q.num_params(), cfg.learning_rate as f32);
        let buffer = ReplayBuffer::new(cfg.buffer_size, obs_dim);
        let schedule = LinearSchedule {
            start: cfg.exploration_initial_eps,
            end: cfg.exploration_final_eps,
            fraction: cfg.exploration_fraction,
        };
        let grad = vec![0.0; q.num_params()];
        let rms = cfg.normalize.as_ref().map(|_| RunningMeanStd::new(obs_dim));
        Ok(Self {
            rms,
            epsilon: cfg.exploration_initial_eps,
            cfg,
            n_actions,
            obs_dim,
            q,
            target,
            adam,
            buffer,
            rng,
            num_timesteps: 0,
            schedule,
            n_updates: 0,
            expect_reset: true,
            fresh_step: false,
            batch: Batch::default(),
            cache: Cache::default(),
            tcache: Cache::default(),
            grad,
        })
    }

    /// Current ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// Env steps seen in training.
    pub fn num_timesteps(&self) -> u64 {
        self.num_timesteps
    }

    /// Env steps after which learning stops: `total_timesteps` rounded up to whole `train_freq`
    /// rollouts (SB3's `OffPolicyAlgorithm.learn` collects a full rollout of `train_freq` steps
    /// while `num_timesteps < total_timesteps`, then trains on it).
    pub fn learning_budget(&self) -> u64 {
        self.cfg.total_timesteps.div_ceil(self.cfg.train_freq) * self.cfg.train_freq
    }

    /// Normalise rows of `x` (`[n, obs_dim]`) in place with the current statistics.
    fn normalize_rows(&self, x: &mut [f32]) {
        if let (Some(rms), Some(nc)) = (&self.rms, &self.cfg.normalize) {
            let d = self.obs_dim;
            let inv: Vec<f32> = (0..d)
                .map(|k| (1.0 / (rms.var[k] + nc.epsilon).sqrt()) as f32)
                .collect();
            let mean: Vec<f32> = rms.mean.iter().map(|m| *m as f32).collect();
            let skip: Vec<bool> = (0..d).map(|k| nc.skip.contains(&k)).collect();
            let c = nc.clip as f32;
            for row in x.chunks_mut(d) {
                for k in 0..d {
                    if !skip[k] {
                        row[k] = ((row[k] - mean[k]) * inv[k]).clamp(-c, c);
                    }
                }
            }
        }
    }

    fn input(&self, obs: &Obs) -> Vec<f32> {
        let mut x: Vec<f32> = obs.iter().map(|v| *v as f32).collect();
        self.normalize_rows(&mut x);
        x
    }

    /// Running observation statistics (when normalising).
    pub fn obs_stats(&self) -> Option<&RunningMeanStd> {
        self.rms.as_ref()
    }

    fn greedy(&self, obs: &Obs) -> Result<usize> {
        let x = self.input(obs);
        let q = self.q.predict_one(&x).map_err(nn_err)?;
        Ok(argmax_f32(&q))
    }

    /// `gradient_steps` Adam steps (SB3 `DQN.train`). Returns the mean loss.
    fn train(&mut self, gradient_steps: usize) -> Result<f64> {
        let b = self.cfg.batch_size;
        let na = self.n_actions;
        let d = self.obs_dim;
        let idx = self
            .buffer
            .sample_indices(gradient_steps * b, &mut self.rng);
        let mut batch = std::mem::take(&mut self.batch);
        self.buffer.gather(&idx, &mut batch);
        self.normalize_rows(&mut batch.obs);
        self.normalize_rows(&mut batch.next_obs);
        // Targets for all minibatches at once (target net is fixed during this call).
        let gamma = self.cfg.gamma as f32;
        let tq = self
            .target
            .forward(&batch.next_obs, gradient_steps * b, &mut self.tcache)
            .map_err(nn_err)?;
        let y: Vec<f32> = (0..gradient_steps * b)
            .map(|i| {
                let row = &tq[i * na..(i + 1) * na];
                let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                batch.rewards[i] + (1.0 - batch.dones[i]) * gamma * m
            })
            .collect();
        let mut grad_out = vec![0.0f32; b * na];
        let mut pred = vec![0.0f32; b];
        let mut gpred = vec![0.0f32; b];
        let mut total = 0.0f64;
        for g in 0..gradient_steps {
            let obs = &batch.obs[g * b * d..(g + 1) * b * d];
            let out = self.q.forward(obs, b, &mut self.cache).map_err(nn_err)?;
            for i in 0..b {
                pred[i] = out[i * na + batch.actions[g * b + i] as usize];
            }
            let loss = smooth_l1(&pred, &y[g * b..(g + 1) * b], &mut gpred).map_err(nn_err)?;
            total += loss as f64;
            grad_out.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..b {
                grad_out[i * na + batch.actions[g * b + i] as usize] = gpred[i];
            }
            self.q
                .backward(&mut self.cache, &grad_out, &mut self.grad)
                .map_err(nn_err)?;
            clip_grad_norm(&mut self.grad, self.cfg.max_grad_norm as f32);
            self.adam
                .step(&mut self.q.params, &self.grad)
                .map_err(nn_err)?;
            self.n_updates += 1;
        }
        self.batch = batch;
        Ok(total / gradient_steps.max(1) as f64)
    }
}

/// A network error inside DQN (shapes are fixed at construction, so only a corrupt
/// checkpoint or a bug reaches this).
fn nn_err(e: NnError) -> RlError {
    match e {
        NnError::ShapeMismatch {
            what,
            expected,
            got,
        } => RlError::ShapeMismatch {
            what,
            expected,
            got,
        },
        other => RlError::Checkpoint(format!("dqn network: {other}")),
    }
}

pub(crate) fn argmax_f32(v: &[f32]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}

#[derive(serde::Serialize, serde::Deserialize)]
struct DqnState {
    agent: String,
    config: DqnConfig,
    q: Mlp,
    target: Mlp,
    adam: Adam,
    num_timesteps: u64,
    epsilon: f64,
    n_updates: u64,
    #[serde(default)]
    rms: Option<RunningMeanStd>,
}

impl Agent for Dqn {
    fn name(&self) -> String {
        if self.cfg.net_arch.is_empty() {
            "DQN (Linear)".into()
        } else {
            "DQN (MLP)".into()
        }
    }

    fn act(&mut self, obs: &Obs, mode: Mode) -> Result<Action> {
        if obs.len() != self.obs_dim {
            return Err(RlError::ShapeMismatch {
                what: "dqn observation",
                expected: self.obs_dim,
                got: obs.len(),
            });
        }
        let learning = self.num_timesteps < self.learning_budget();
        if mode == Mode::Explore && self.expect_reset && learning {
            if let Some(rms) = self.rms.as_mut() {
                rms.update(obs); // the first observation of an episode (VecNormalize on reset)
            }
        }
        if mode == Mode::Explore {
            self.expect_reset = false;
        }
        let eps = match mode {
            Mode::Explore if self.num_timesteps < self.cfg.learning_starts => 1.0,
            Mode::Explore => self.epsilon,
            Mode::Evaluate => self
                .cfg
                .eval_epsilon
                .unwrap_or(self.cfg.exploration_final_eps),
        };
        if eps > 0.0 && self.rng.random::<f64>() < eps {
            return Ok(Action::Discrete(self.rng.random_range(0..self.n_actions)));
        }
        Ok(Action::Discrete(self.greedy(obs)?))
    }

    fn observe(&mut self, t: &Transition) -> Result<()> {
        self.fresh_step = false;
        if self.num_timesteps >= self.learning_budget() {
            return Ok(()); // learning budget spent
        }
        let a = match t.action {
            Action::Discrete(a) if a < self.n_actions => a,
            other => {
                return Err(RlError::UnsupportedSpace {
                    agent: "dqn".into(),
                    what: format!("action {other:?}"),
                })
            }
        };
        self.buffer.push(t, a);
        self.num_timesteps += 1;
        self.fresh_step = true;
        if t.done() {
            self.expect_reset = true;
        } else if let Some(rms) = self.rms.as_mut() {
            rms.update(&t.next_obs);
        }
        if self.num_timesteps % self.cfg.target_update_interval == 0 {
            self.target.params.copy_from_slice(&self.q.params);
        }
        self.epsilon = self
            .schedule
            .at_step(self.num_timesteps, self.cfg.total_timesteps);
        Ok(())
    }

    fn update(&mut self) -> Result<Metrics> {
        let n = self.num_timesteps;
        if !std::mem::take(&mut self.fresh_step)
            || n % self.cfg.train_freq != 0
            || n <= self.cfg.learning_starts
            || n > self.learning_budget()
        {
            return Ok(Metrics::none());
        }
        // Called once per env step, so train only on the step that completed a rollout.
        let steps = if self.cfg.gradient_steps < 0 {
            self.cfg.train_freq as usize
        } else {
            self.cfg.gradient_steps as usize
        };
        if steps == 0 || self.buffer.is_empty() {
            return Ok(Metrics::none());
        }
        let loss = self.train(steps)?;
        if !loss.is_finite() {
            return Err(RlError::NonFinite {
                what: "dqn loss".into(),
            });
        }
        Ok(Metrics {
            updated: true,
            values: Default::default(),
        }
        .with("loss", loss)
        .with("epsilon", self.epsilon)
        .with("n_updates", self.n_updates as f64))
    }

    fn save(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(DqnState {
            agent: "dqn".into(),
            config: self.cfg.clone(),
            q: self.q.clone(),
            target: self.target.clone(),
            adam: self.adam.clone(),
            num_timesteps: self.num_timesteps,
            epsilon: self.epsilon,
            n_updates: self.n_updates,
            rms: self.rms.clone(),
        })?)
    }

    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: DqnState = serde_json::from_value(state.clone())?;
        if s.agent != "dqn"
            || s.q.num_params() != self.q.num_params()
            || s.q.output_dim() != self.n_actions
        {
            return Err(RlError::Checkpoint(
                "DQN checkpoint does not match this network".into(),
            ));
        }
        self.q = s.q;
        self.target = s.target;
        self.adam = s.adam;
        self.num_timesteps = s.num_timesteps;
        self.epsilon = s.epsilon;
        self.n_updates = s.n_updates;
        if s.rms.is_some() != self.rms.is_some() {
            return Err(RlError::Checkpoint(
                "DQN checkpoint normalisation does not match the config".into(),
            ));
        }
        self.rms = s.rms;
        Ok(())
    }

    fn q_values(&self, obs: &Obs) -> Result<Option<Vec<(f64, f64)>>> {
        let x = self.input(obs);
        Ok(Some(
            self.q
                .predict_one(&x)
                .map_err(nn_err)?
                .into_iter()
                .map(|q| (q as f64, 0.0))
                .collect(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(total: u64, train_freq: u64, gradient_steps: i64) -> DqnConfig {
        DqnConfig {
            learning_rate: 1e-3,
            buffer_size: 1000,
            learning_starts: 0,
            batch_size: 4,
            train_freq,
            gradient_steps,
            target_update_interval: 5,
            exploration_fraction: 0.5,
            exploration_final_eps: 0.1,
            total_timesteps: total,
            net_arch: vec![8],
            eval_epsilon: Some(0.0),
            ..DqnConfig::default()
        }
    }

    fn observe(agent: &mut Dqn, k: u64) {
        let x = (k % 7) as f64 / 7.0;
        let obs = Obs::from([x, -x]);
        let action = agent.act(&obs, Mode::Explore).unwrap();
        agent
            .observe(&Transition {
                obs,
                action,
                reward: 1.0,
                next_obs: Obs::from([x + 0.1, -x]),
                terminated: k % 11 == 10,
                truncated: false,
            })
            .unwrap();
    }

    fn step(agent: &mut Dqn, k: u64) -> Metrics {
        observe(agent, k);
        agent.update().unwrap()
    }

    /// SB3 trains on whole `train_freq` rollouts: `learn(total_timesteps=10)` with
    /// `train_freq=4` collects 12 steps and trains after steps 4, 8 and 12.
    #[test]
    fn learning_ends_with_the_rollout_that_reaches_total_timesteps() {
        let space = Space::Discrete { n: 2 };
        let mut a = Dqn::new(small(10, 4, 3), 2, &space, 0).unwrap();
        assert_eq!(a.learning_budget(), 12);
        let mut trained_at = Vec::new();
        for k in 1..=30 {
            if step(&mut a, k).updated {
                trained_at.push(k);
            }
        }
        assert_eq!(trained_at, vec![4, 8, 12]);
        assert_eq!(a.num_timesteps(), 12);
        assert_eq!(a.n_updates, 9);
        // CartPole's zoo budget: 5e4 steps in rollouts of 256 is 196 rollouts.
        let z = Dqn::new(small(50_000, 256, 1), 2, &space, 0).unwrap();
        assert_eq!(z.learning_budget(), 50_176);
    }

    /// Target copied every `target_update_interval` env steps (SB3 `_on_step`), not per
    /// gradient step; ε follows SB3's LinearSchedule over `exploration_fraction · total`.
    #[test]
    fn target_updates_count_env_steps_and_epsilon_is_linear() {
        let space = Space::Discrete { n: 2 };
        let mut a = Dqn::new(small(40, 2, 4), 2, &space, 1).unwrap();
        let mut trained_since_copy = false;
        for k in 1..=40 {
            observe(&mut a, k);
            // SB3 order: `_on_step` (the copy) after each env step, training after the rollout.
            if k % 5 == 0 {
                trained_since_copy = false;
            }
            assert_eq!(
                a.target.params == a.q.params,
                !trained_since_copy,
                "step {k}"
            );
            let trained = a.update().unwrap().updated;
            assert_eq!(trained, k % 2 == 0, "step {k}");
            trained_since_copy |= trained;
            let progress = k as f64 / 40.0;
            let want = if progress > 0.5 {
                0.1
            } else {
                1.0 + progress * (0.1 - 1.0) / 0.5
            };
            assert!((a.epsilon() - want).abs() < 1e-12, "eps at {k}");
        }
    }

    /// `eval_epsilon = 0` evaluates greedily (SB3 `predict(deterministic=True)`).
    #[test]
    fn greedy_evaluation_is_the_argmax_of_q() {
        let space = Space::Discrete { n: 3 };
        let mut a = Dqn::new(small(100, 4, 1), 2, &space, 2).unwrap();
        for k in 0..50 {
            let obs = Obs::from([k as f64 * 0.37 - 3.0, (k as f64).sin()]);
            let q = a.q_values(&obs).unwrap().unwrap();
            let want = (0..3)
                .max_by(|&i, &j| q[i].0.partial_cmp(&q[j].0).unwrap())
                .unwrap();
            assert_eq!(a.act(&obs, Mode::Evaluate).unwrap(), Action::Discrete(want));
        }
    }
}
