//! The continuous imitation agent behind `gprl imitate --method csil|bc|iqlearn`, an
//! [`Agent`] for gprl's training loop and run folders:
//!
//! * the first training call (`act` in explore mode) reads the demonstrations and pretrains:
//!   BC (CSIL and BC; π, π_BC and π_R start as the BC policy) and CSIL's critic pretraining;
//! * acting: a draw of the squashed Gaussian while training, its mode in evaluation, rescaled to
//!   the env's bounds;
//! * `update`: once `learning_starts` env steps are stored, one CSIL or IQ-Learn step per env
//!   step on `batch_size` demonstration + `batch_size` online rows (BC never updates online).
//!
//! Streams of the seed: `"init"` (weights), `"pretrain"` (BC and critic minibatches), `"act"`,
//! `"train"` (online minibatches and draws).

use super::bc::{gather, train_bc};
use super::config::{ImitationConfig, Method};
use super::critic::new_critic;
use super::csil::pretrain::pretrain_critic;
use super::csil::update::{csil_step, StepConfig};
use super::iqlearn::update::iqlearn_step;
use super::nets::{Minibatch, Nets, PolicyAdam, Work};
use super::policy::{PolicyPass, StationaryPolicy};
use crate::demos::format::{scale, unscale, ACTION_MARGIN};
use crate::demos::{DemoTransitions, Demonstrations};
use crate::error::ImitationError;
use gprl_envs::{Action, Obs, Space, Vector};
use gprl_nn::Adam;
use gprl_rl::agent::{Agent, Metrics, Mode, Transition};
use gprl_rl::buffer::{ContinuousBatch, ContinuousReplayBuffer};
use gprl_rl::seeding::derive_seed;
use gprl_rl::{Result as RlResult, RlError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rl(e: ImitationError) -> RlError {
    RlError::Checkpoint(format!("imitation: {e}"))
}

/// Metrics every this many updates (the run's `updates.csv`).
const LOG_EVERY: u64 = 1000;

/// The agent.
pub struct ImitationAgent {
    cfg: ImitationConfig,
    low: Vec<f64>,
    high: Vec<f64>,
    nets: Nets,
    demos: Option<DemoTransitions>,
    buffer: ContinuousReplayBuffer,
    pretrain_rng: ChaCha8Rng,
    act_rng: ChaCha8Rng,
    train_rng: ChaCha8Rng,
    pretrained: bool,
    num_timesteps: u64,
    n_updates: u64,
    pretrain_stats: Vec<(String, f64)>,
    ws: Work,
    batch: ContinuousBatch,
    mb: Minibatch,
    oi: Vec<usize>,
    act_noise: Vec<f32>,
    act_pass: PolicyPass,
}

/// Everything training needs to continue bit for bit (a run's resume point): the checkpoint
/// state, the replay buffer, the three random streams and the pretraining statistics. The
/// demonstrations are read again from their file.
#[derive(serde::Serialize, serde::Deserialize)]
struct TrainingState {
    agent: serde_json::Value,
    buffer: gprl_rl::buffer::ContinuousBufferState,
    pretrain_rng: ChaCha8Rng,
    act_rng: ChaCha8Rng,
    train_rng: ChaCha8Rng,
    pretrain_stats: Vec<(String, f64)>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct State {
    agent: String,
    method: Method,
    nets: Nets,
    pretrained: bool,
    num_timesteps: u64,
    n_updates: u64,
}

impl ImitationAgent {
    /// A new agent for `obs_dim` observations and a bounded `Box` action space.
    pub fn new(
        cfg: ImitationConfig,
        obs_dim: usize,
        space: &Space,
        seed: u64,
    ) -> crate::Result<Self> {
        cfg.validate()?;
        let (low, high) = match space {
            Space::Box { low, high }
                if !low.is_empty()
                    && low
                        .iter()
                        .zip(high)
                        .all(|(l, h)| l.is_finite() && h.is_finite() && l < h) =>
            {
                (low.clone(), high.clone())
            }
            other => {
                return Err(ImitationError::InvalidConfig {
                    field: "action space",
                    value: format!("{other:?}"),
                    reason: "continuous imitation needs a bounded Box",
                })
            }
        };
        let d = low.len();
        let mut init = ChaCha8Rng::seed_from_u64(derive_seed(seed, "init"));
        let policy = StationaryPolicy::new(obs_dim, d, &cfg.policy, &mut init)?;
        let critic = new_critic(obs_dim, d, &cfg.critic_hidden, &mut init)?;
        let nets = Nets {
            policy_adam: PolicyAdam::new(&policy, cfg.actor_lr as f32),
            critic_target: critic.clone(),
            critic_adam: Adam::new(critic.num_params(), cfg.critic_lr as f32),
            critic,
            policy,
            bc_policy: None,
            reward_policy: None,
        };
        Ok(Self {
            buffer: ContinuousReplayBuffer::new(cfg.buffer_size, obs_dim, d),
            low,
            high,
            nets,
            demos: None,
            pretrain_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "pretrain")),
            act_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "act")),
            train_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "train")),
            pretrained: false,
            num_timesteps: 0,
            n_updates: 0,
            pretrain_stats: Vec::new(),
            ws: Work::default(),
            batch: ContinuousBatch::default(),
            mb: Minibatch::default(),
            oi: Vec::new(),
            act_noise: Vec::new(),
            act_pass: PolicyPass::default(),
            cfg,
        })
    }

    /// The policy.
    pub fn policy(&self) -> &StationaryPolicy {
        &self.nets.policy
    }
    /// The learned networks.
    pub fn nets(&self) -> &Nets {
        &self.nets
    }
    /// Online updates done.
    pub fn n_updates(&self) -> u64 {
        self.n_updates
    }

    /// The demonstrations as SARSA transitions: the file read, cut to `n_demos` and checked
    /// against this agent's dimensions and bounds.
    fn read_demos(&self) -> crate::Result<DemoTransitions> {
        let mut d = Demonstrations::read(std::path::Path::new(&self.cfg.demos))?;
        if let Some(n) = self.cfg.n_demos {
            if n > d.episodes.len() {
                return Err(ImitationError::Demos {
                    path: self.cfg.demos.clone(),
                    why: format!(
                        "{n} demonstrations asked for, the file holds {}",
                        d.episodes.len()
                    ),
                });
            }
            d = d.take(n);
        }
        d.check_env(
            &d.env.clone(),
            self.nets.policy.obs_dim(),
            &self.low,
            &self.high,
        )
        .map_err(|why| ImitationError::Demos {
            path: self.cfg.demos.clone(),
            why,
        })?;
        Ok(d.transitions())
    }

    /// Read the demonstrations and pretrain (idempotent); called by the first training action.
    pub fn pretrain(&mut self) -> crate::Result<()> {
        if self.pretrained {
            return Ok(());
        }
        let t = self.read_demos()?;
        if self.cfg.method != Method::Iqlearn {
            let (mse, nll) = train_bc(
                &mut self.nets.policy,
                &t,
                &self.cfg.bc,
                &mut self.pretrain_rng,
            )?;
            self.pretrain_stats.push(("bc_mse".into(), mse as f64));
            self.pretrain_stats.push(("bc_nll".into(), nll as f64));
            self.nets.bc_policy = Some(self.nets.policy.clone());
            self.nets.reward_policy = Some(self.nets.policy.clone());
        }
        if self.cfg.method == Method::Csil {
            let (td, p) = pretrain_critic(
                &mut self.nets,
                &t,
                self.cfg.critic_pretrain_steps,
                self.cfg.critic_pretrain_lr,
                self.cfg.gamma as f32,
                self.cfg.tau as f32,
                self.cfg.batch_size,
                self.cfg.negative_reward,
                self.cfg.grad_penalty as f32,
                &mut self.ws,
                &mut self.pretrain_rng,
            )?;
            self.pretrain_stats
                .push(("critic_pretrain_td".into(), td as f64));
            self.pretrain_stats
                .push(("critic_pretrain_penalty".into(), p as f64));
        }
        self.demos = Some(t);
        self.pretrained = true;
        Ok(())
    }

    /// Fill `self.mb` with `batch_size` demonstration rows, then `batch_size` online rows
    /// (reusing every buffer).
    fn minibatch(&mut self) {
        let b = self.cfg.batch_size;
        let demos = self.demos.as_ref().expect("pretrained");
        let (od, ad) = (demos.obs_dim, demos.action_dim);
        let di = &mut self.ws.s.idx;
        di.clear();
        di.extend((0..b).map(|_| self.train_rng.random_range(0..demos.len())));
        let mb = &mut self.mb;
        mb.n_demo = b;
        gather(&demos.obs, od, di, &mut mb.obs);
        gather(&demos.actions, ad, di, &mut mb.actions);
        gather(&demos.next_obs, od, di, &mut mb.next_obs);
        mb.dones.clear();
        mb.dones.extend(di.iter().map(|&i| demos.dones[i]));
        self.buffer
            .sample_indices_into(b, &mut self.train_rng, &mut self.oi);
        self.buffer.gather(&self.oi, &mut self.batch);
        mb.obs.extend_from_slice(&self.batch.obs);
        mb.actions.extend_from_slice(&self.batch.actions);
        mb.next_obs.extend_from_slice(&self.batch.next_obs);
        mb.dones.extend_from_slice(&self.batch.dones);
    }

    fn env_action(&self, a: &[f32]) -> RlResult<Action> {
        let v: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(j, x)| {
                unscale(*x as f64, self.low[j], self.high[j]).clamp(self.low[j], self.high[j])
            })
            .collect();
        Ok(Action::Continuous(Vector::from_slice(&v)?))
    }
}

impl Agent for ImitationAgent {
    fn name(&self) -> String {
        self.cfg.method.name().to_uppercase()
    }

    fn act(&mut self, obs: &Obs, mode: Mode) -> RlResult<Action> {
        let o: Vec<f32> = obs.to_vec().iter().map(|v| *v as f32).collect();
        match mode {
            Mode::Evaluate => {
                let a = self.nets.policy.mode(&o).map_err(rl)?;
                self.env_action(&a)
            }
            Mode::Explore => {
                self.pretrain().map_err(rl)?;
                let d = self.nets.policy.act_dim();
                super::actor::normals_into(&mut self.act_rng, d, &mut self.act_noise);
                self.nets
                    .policy
                    .sample(&o, 1, &self.act_noise, &mut self.act_pass)
                    .map_err(rl)?;
                let a = std::mem::take(&mut self.act_pass.sample.actions);
                let action = self.env_action(&a);
                self.act_pass.sample.actions = a;
                action
            }
        }
    }

    fn observe(&mut self, t: &Transition) -> RlResult<()> {
        let a = match &t.action {
            Action::Continuous(v) => v.to_vec(),
            Action::Discrete(_) => {
                return Err(RlError::UnsupportedSpace {
                    agent: "imitation".into(),
                    what: "discrete action".into(),
                })
            }
        };
        let scaled: Vec<f32> = a
            .iter()
            .enumerate()
            .map(|(j, x)| {
                let edge = 1.0 - ACTION_MARGIN;
                scale(*x, self.low[j], self.high[j]).clamp(-edge, edge) as f32
            })
            .collect();
        self.buffer.push(
            &t.obs.to_vec(),
            &scaled,
            t.reward,
            &t.next_obs.to_vec(),
            t.terminated,
        );
        self.num_timesteps += 1;
        Ok(())
    }

    fn update(&mut self) -> RlResult<Metrics> {
        if self.cfg.method == Method::Bc
            || !self.pretrained
            || self.num_timesteps < self.cfg.learning_starts
        {
            return Ok(Metrics::none());
        }
        self.minibatch();
        let mb = &self.mb;
        let mut m = Metrics {
            updated: true,
            ..Metrics::default()
        };
        let log = self.n_updates % LOG_EVERY == 0;
        match self.cfg.method {
            Method::Csil => {
                let sc = StepConfig {
                    gamma: self.cfg.gamma as f32,
                    tau: self.cfg.tau as f32,
                    ent_coef: self.cfg.ent_coef as f32,
                    reward_lr: self.cfg.reward_lr as f32,
                    negative: self.cfg.negative_reward,
                    grad_penalty: self.cfg.grad_penalty as f32,
                    kl_scale: self.cfg.kl_scale as f32,
                };
                let st = csil_step(&mut self.nets, mb, &sc, &mut self.ws, &mut self.train_rng)
                    .map_err(rl)?;
                if log {
                    m = m
                        .with("td", st.td as f64)
                        .with("penalty", st.penalty as f64)
                        .with("actor_loss", st.actor as f64)
                        .with("reward_loss", st.reward as f64)
                        .with("expert_reward", st.expert_reward as f64)
                        .with("kl_estimate", st.kl as f64);
                }
            }
            Method::Iqlearn => {
                let st = iqlearn_step(
                    &mut self.nets,
                    mb,
                    self.cfg.gamma as f32,
                    self.cfg.ent_coef as f32,
                    &mut self.ws,
                    &mut self.train_rng,
                )
                .map_err(rl)?;
                if log {
                    m = m
                        .with("critic_loss", st.critic as f64)
                        .with("expert_reward", st.expert_reward as f64)
                        .with("actor_loss", st.actor as f64);
                }
            }
            Method::Bc => {}
        }
        if self.n_updates == 0 {
            for (k, v) in &self.pretrain_stats {
                m = m.with(k, *v);
            }
        }
        self.n_updates += 1;
        Ok(m)
    }

    fn save(&self) -> RlResult<serde_json::Value> {
        Ok(serde_json::to_value(State {
            agent: "imitation".into(),
            method: self.cfg.method,
            nets: self.nets.clone(),
            pretrained: self.pretrained,
            num_timesteps: self.num_timesteps,
            n_updates: self.n_updates,
        })?)
    }

    fn save_training(&self) -> RlResult<Option<serde_json::Value>> {
        Ok(Some(serde_json::to_value(TrainingState {
            agent: self.save()?,
            buffer: self.buffer.to_state(),
            pretrain_rng: self.pretrain_rng.clone(),
            act_rng: self.act_rng.clone(),
            train_rng: self.train_rng.clone(),
            pretrain_stats: self.pretrain_stats.clone(),
        })?))
    }

    fn can_resume(&self) -> bool {
        true
    }

    fn load_training(&mut self, state: &serde_json::Value) -> RlResult<()> {
        let s: TrainingState = serde_json::from_value(state.clone())?;
        // Everything that can fail first, so that an error changes nothing.
        let saved: State = serde_json::from_value(s.agent.clone())?;
        let demos = if saved.pretrained {
            Some(self.read_demos().map_err(rl)?)
        } else {
            None
        };
        let mut buffer = self.buffer.clone();
        buffer.load_state(&s.buffer)?;
        self.load(&s.agent)?;
        self.buffer = buffer;
        self.demos = demos;
        self.pretrain_rng = s.pretrain_rng;
        self.act_rng = s.act_rng;
        self.train_rng = s.train_rng;
        self.pretrain_stats = s.pretrain_stats;
        Ok(())
    }

    fn load(&mut self, state: &serde_json::Value) -> RlResult<()> {
        let s: State = serde_json::from_value(state.clone())?;
        let bad = |why: String| Err(RlError::Checkpoint(format!("imitation checkpoint {why}")));
        if s.agent != "imitation" {
            return bad(format!("is of agent {:?}", s.agent));
        }
        if s.method != self.cfg.method {
            return bad(format!(
                "is of method {}, the config trains {}",
                s.method.name(),
                self.cfg.method.name()
            ));
        }
        let same = |a: &StationaryPolicy, b: &StationaryPolicy| {
            a.head.shape == b.head.shape
                && a.trunk.params.len() == b.trunk.params.len()
                && a.head.params.len() == b.head.params.len()
                && a.obs_dim() == b.obs_dim()
        };
        if !same(&s.nets.policy, &self.nets.policy)
            || s.nets.critic.params.len() != self.nets.critic.params.len()
        {
            return bad("does not match this agent's networks".into());
        }
        s.nets.policy.check().map_err(rl)?;
        self.nets = s.nets;
        self.pretrained = s.pretrained;
        self.num_timesteps = s.num_timesteps;
        self.n_updates = s.n_updates;
        Ok(())
    }
}
