//! GP-Q and GP-SARSA: Algorithm 3.1 of the thesis ("Adjusted GP-Q/GP-SARSA"), with the
//! original code's mistakes fixed.
//!
//! * Behaviour policy: Thompson sampling (default) — argmax over actions of **one** draw from the
//!   joint posterior of q(s, a) over all actions of the state (the original averaged 10 draws);
//!   UCB (mean + β sd); ε-greedy with a linear schedule; optional uniformly random start steps.
//! * Every `batch_size` env steps: TD(0) targets for the newest transitions from the current
//!   posterior mean — GP-Q `r + γ max_a' μ(s', a')`, GP-SARSA `r + γ μ(s', a')` with a' the action
//!   actually taken next (the original drew a separate a') — with **no bootstrap through
//!   termination** but bootstrapping through truncation; each transition enters the FIFO dataset
//!   exactly once (capped at `budget`, never recomputed); then `fit_epochs × fit_num_batches` Adam
//!   steps on minibatches of `fit_batch_size` drawn without replacement from the whole dataset
//!   (`num_data` = dataset size), warm-started (model and Adam state persist).
//! * Early stop: after `consecutive` training episodes in a row with return ≥ `threshold` the
//!   model is frozen (episodes still run and count). Optional per-refit learning-rate decay.
//! * Action encoding: `index` (the thesis: action index appended as one more continuous input),
//!   `one_hot`, or `per_action` (one GP per action = a product kernel k_s(s, s') · δ(a, a'); the
//!   joint over the actions of a state is then block diagonal, so independent draws are exact).

pub mod model;

use crate::agent::{discrete_n, Agent, Metrics, Mode, Transition};
use crate::error::{Result, RlError};
use crate::exploration::{Exploration, LinearSchedule};
use gprl_envs::{Action, Obs, Space};
use model::{ExactRbf, QModel};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// Off-policy (Q-learning target) or on-policy (SARSA target).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// GP-Q: y = r + γ max_a' μ(s', a').
    Q,
    /// GP-SARSA: y = r + γ μ(s', a'), a' the next action actually taken.
    Sarsa,
}

/// Which GP models q.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// One sparse variational GP layer (`gprl_gp::svgp`).
    Svgp,
    /// Deep GP: `hidden_layers` layers of `hidden_units` SVGP units + output layer (`gprl_gp::dgp`).
    Dgp,
    /// Exact GP with fixed hyperparameters (small budgets; tests).
    Exact,
}

/// How the action enters the GP input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionEncoding {
    /// `[s, a]` with the index a as a real number (the thesis).
    Index,
    /// `[s, onehot(a)]`.
    OneHot,
    /// One GP per action over `s` (product kernel with a Kronecker-delta action kernel).
    PerAction,
}

/// Initialisation of the inducing inputs (maps to `gprl_gp::svgp::InducingInit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InducingInitKind {
    /// i.i.d. standard normal (the thesis code; inputs are normalised).
    StandardNormal,
    /// k-means on the first refit's data.
    Kmeans,
    /// A random subset of the first refit's data.
    RandomSubset,
}

impl From<InducingInitKind> for gprl_gp::svgp::InducingInit {
    fn from(k: InducingInitKind) -> Self {
        match k {
            InducingInitKind::StandardNormal => gprl_gp::svgp::InducingInit::StandardNormal,
            InducingInitKind::Kmeans => gprl_gp::svgp::InducingInit::Kmeans,
            InducingInitKind::RandomSubset => gprl_gp::svgp::InducingInit::RandomSubset,
        }
    }
}

/// Early stopping of updates (thesis section 3.5.1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyStop {
    /// Return at or above which an episode counts (CartPole 500, Lunar Lander 200).
    pub threshold: f64,
    /// Consecutive episodes needed (thesis: 5).
    #[serde(default = "five")]
    pub consecutive: u32,
}
fn five() -> u32 {
    5
}

/// GP-Q / GP-SARSA hyperparameters (thesis Table D.2 and the notes' table).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpqConfig {
    /// `q` or `sarsa`.
    pub algorithm: Algorithm,
    /// `svgp`, `dgp` or `exact`.
    pub model: ModelKind,
    /// Inducing points per unit M (thesis: SVGP 512, DGP 128).
    pub num_inducing: usize,
    /// DGP hidden layers (thesis: 4).
    pub hidden_layers: usize,
    /// DGP units per hidden layer (thesis: CartPole 4, Lunar 9 = input dim).
    pub hidden_units: usize,
    /// DGP Monte Carlo samples in prediction, and in the ELBO unless `train_mc_samples` is set
    /// (thesis: 10).
    pub mc_samples: usize,
    /// DGP Monte Carlo samples in the training ELBO if different from `mc_samples` (default: the
    /// same). Doubly stochastic VI is unbiased for any S ≥ 1 (Salimbeni & Deisenroth train with
    /// S = 1); the cost of an Adam step is proportional to S.
    pub train_mc_samples: Option<usize>,
    /// Initial kernel lengthscale (also the exact model's fixed one).
    pub lengthscale: f64,
    /// Initial signal variance.
    pub signal_variance: f64,
    /// DGP: initial signal variance of the output layer if different from `signal_variance`
    /// (default: the same), so the output can start at the scale of the Q values while the
    /// hidden layers stay near their (identity / PCA) mean functions.
    pub output_signal_variance: Option<f64>,
    /// Initial likelihood noise variance.
    pub noise_variance: f64,
    /// Discount γ (0.99).
    pub gamma: f64,
    /// Refit every this many env steps (CartPole 32, Lunar 128).
    pub batch_size: u64,
    /// FIFO dataset capacity (CartPole 10 000-20 000, Lunar 20 000).
    pub budget: usize,
    /// Minibatch size of a refit (CartPole 128, Lunar 512).
    pub fit_batch_size: usize,
    /// Minibatches per refit (CartPole 30, Lunar 7).
    pub fit_num_batches: usize,
    /// Passes per refit (1).
    pub fit_epochs: usize,
    /// Adam learning rate (CartPole 1e-3, Lunar 5e-3).
    pub learning_rate: f64,
    /// Multiply the learning rate by this after every refit (1 = no decay).
    pub lr_decay: f64,
    /// Uniformly random actions at the start, with no fitting until they run out (CartPole 100).
    pub random_starts: u64,
    /// Behaviour policy.
    pub exploration: Exploration,
    /// Evaluation policy; `None` = the behaviour policy (what the thesis did). `greedy` = argmax of
    /// the posterior mean.
    pub eval_exploration: Option<EvalPolicy>,
    /// Stop updates after consecutive good episodes.
    pub early_stop: Option<EarlyStop>,
    /// Action encoding.
    pub action_encoding: ActionEncoding,
    /// Inducing-input initialisation (thesis: standard normal).
    pub inducing_init: InducingInitKind,
    /// When TD targets are computed (see [`TargetMode`]).
    pub targets: TargetMode,
    /// DGP: how posterior means (TD targets, greedy and UCB actions) are formed —
    /// `monte_carlo` (the `mc_samples`-sample mixture, the thesis) or `mean_propagation`
    /// (hidden layers fed their predecessors' means: deterministic, no Monte Carlo noise to bias
    /// the max over actions of a TD target). Thompson draws always sample every layer.
    pub dgp_prediction: gprl_gp::dgp::DgpPrediction,
}

/// When TD targets are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetMode {
    /// Once, when a transition enters the dataset, never recomputed (the thesis).
    Fixed,
    /// Recomputed at every refit for the minibatch samples from the model as it was at the start
    /// of the refit (a target network, as DQN). Stale early targets otherwise pin the value of
    /// rarely taken actions (measured on CartPole: the policy locks onto one action).
    Refit,
}

/// Evaluation policy choice.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvalPolicy {
    /// argmax of the posterior mean.
    Greedy,
    /// One joint posterior draw per step.
    Thompson,
}

impl Default for GpqConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Q,
            model: ModelKind::Svgp,
            num_inducing: 512,
            hidden_layers: 0,
            hidden_units: 4,
            mc_samples: 10,
            train_mc_samples: None,
            lengthscale: 1.0,
            signal_variance: 1.0,
            output_signal_variance: None,
            noise_variance: 1.0,
            gamma: 0.99,
            batch_size: 32,
            budget: 10_000,
            fit_batch_size: 128,
            fit_num_batches: 30,
            fit_epochs: 1,
            learning_rate: 1e-3,
            lr_decay: 1.0,
            random_starts: 100,
            exploration: Exploration::Thompson,
            eval_exploration: None,
            early_stop: None,
            action_encoding: ActionEncoding::Index,
            inducing_init: InducingInitKind::StandardNormal,
            targets: TargetMode::Fixed,
            dgp_prediction: gprl_gp::dgp::DgpPrediction::MonteCarlo,
        }
    }
}

impl GpqConfig {
    /// Table label, e.g. `"GP-Q (SVGP)"`.
    pub fn label(&self) -> String {
        let a = match self.algorithm {
            Algorithm::Q => "GP-Q",
            Algorithm::Sarsa => "GP-SARSA",
        };
        let m = match self.model {
            ModelKind::Svgp => "SVGP",
            ModelKind::Dgp => "DGP",
            ModelKind::Exact => "exact GP",
        };
        match self.targets {
            TargetMode::Fixed => format!("{a} ({m})"),
            TargetMode::Refit => format!("{a} ({m}, refit targets)"),
        }
    }

    /// Check ranges; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("gpq.{n}");
        let pos = |n: &str, v: f64| -> Result<()> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(RlError::invalid(f(n), v, "must be > 0"))
            }
        };
        pos("lengthscale", self.lengthscale)?;
        pos("signal_variance", self.signal_variance)?;
        pos("noise_variance", self.noise_variance)?;
        if let Some(v) = self.output_signal_variance {
            pos("output_signal_variance", v)?;
        }
        pos("learning_rate", self.learning_rate)?;
        if !(self.lr_decay > 0.0 && self.lr_decay <= 1.0) {
            return Err(RlError::invalid(
                f("lr_decay"),
                self.lr_decay,
                "must be in (0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(RlError::invalid(
                f("gamma"),
                self.gamma,
                "must be in [0, 1]",
            ));
        }
        for (n, v) in [
            ("num_inducing", self.num_inducing),
            ("budget", self.budget),
            ("fit_batch_size", self.fit_batch_size),
            ("fit_num_batches", self.fit_num_batches),
            ("fit_epochs", self.fit_epochs),
            ("mc_samples", self.mc_samples),
            ("hidden_units", self.hidden_units),
        ] {
            if v == 0 {
                return Err(RlError::invalid(f(n), v, "must be >= 1"));
            }
        }
        if self.train_mc_samples == Some(0) {
            return Err(RlError::invalid(f("train_mc_samples"), 0, "must be >= 1"));
        }
        if self.batch_size == 0 {
            return Err(RlError::invalid(
                f("batch_size"),
                self.batch_size,
                "must be >= 1",
            ));
        }
        if self.model == ModelKind::Exact && self.budget > 3000 {
            return Err(RlError::invalid(
                f("budget"),
                self.budget,
                "exact GP: at most 3000 (O(N^3) refits)",
            ));
        }
        if self.model == ModelKind::Dgp && self.hidden_layers == 0 {
            return Err(RlError::invalid(
                f("hidden_layers"),
                0,
                "a DGP needs >= 1 hidden layer (use model = \"svgp\")",
            ));
        }
        match self.exploration {
            Exploration::Ucb { beta } if !(beta >= 0.0) => {
                return Err(RlError::invalid(
                    f("exploration.beta"),
                    beta,
                    "must be >= 0",
                ))
            }
            Exploration::EpsilonGreedy { start, end, steps } => {
                if !(0.0..=1.0).contains(&start) || !(0.0..=1.0).contains(&end) {
                    return Err(RlError::invalid(
                        f("exploration.start/end"),
                        format!("{start}/{end}"),
                        "must be in [0, 1]",
                    ));
                }
                if steps == 0 {
                    return Err(RlError::invalid(f("exploration.steps"), 0, "must be >= 1"));
                }
            }
            _ => {}
        }
        if let Some(es) = self.early_stop {
            if es.consecutive == 0 {
                return Err(RlError::invalid(
                    f("early_stop.consecutive"),
                    0,
                    "must be >= 1",
                ));
            }
        }
        Ok(())
    }
}

/// A transition waiting for its TD target (SARSA: for the next action).
#[derive(Clone, Debug)]
struct Pending {
    obs: Obs,
    action: usize,
    reward: f64,
    next_obs: Obs,
    terminated: bool,
    /// SARSA: the action taken at `next_obs` (None until known).
    next_action: Option<usize>,
    /// The episode ended here by truncation (SARSA bootstraps with a policy draw at `next_obs`).
    truncated: bool,
}

/// The parts of a TD target: `reward + γ · max over acts of q(next_obs, a)` (no bootstrap if
/// `acts` is empty, i.e. terminated).
#[derive(Clone, Debug)]
struct Boot {
    reward: f64,
    next_obs: Obs,
    acts: Vec<usize>,
}

/// Builds the models of a GP-Q agent (the GP crate's models plug in here).
pub type ModelFactory =
    dyn Fn(&GpqConfig, usize, &[f64], &[f64], u64) -> Result<Box<dyn QModel>> + Send + Sync;

/// The GP-Q / GP-SARSA agent.
pub struct GpqAgent {
    cfg: GpqConfig,
    obs_dim: usize,
    n_actions: usize,
    /// One model (`index`, `one_hot`) or one per action (`per_action`); empty until the first refit.
    models: Vec<Box<dyn QModel>>,
    /// FIFO dataset: inputs (row-major, `input_dim` wide) and targets; one deque per model.
    data_x: Vec<VecDeque<Vec<f64>>>,
    data_y: Vec<VecDeque<f64>>,
    /// What the TD target of each dataset entry is made of (for `TargetMode::Refit`).
    data_boot: Vec<VecDeque<Boot>>,
    pending: Vec<Pending>,
    rng: ChaCha8Rng,
    seed: u64,
    steps: u64,
    since_refit: u64,
    refits: u64,
    lr: f64,
    good_streak: u32,
    frozen: bool,
    last_neg_elbo: f64,
    factory: Box<ModelFactory>,
}

fn default_factory(
    cfg: &GpqConfig,
    dim: usize,
    _x: &[f64],
    _y: &[f64],
    seed: u64,
) -> Result<Box<dyn QModel>> {
    match cfg.model {
        ModelKind::Exact => Ok(Box::new(ExactRbf::new(
            dim,
            cfg.lengthscale,
            cfg.signal_variance,
            cfg.noise_variance,
        ))),
        ModelKind::Svgp | ModelKind::Dgp => crate::gpq_models::build(cfg, dim, _x, _y, seed),
    }
}

impl GpqAgent {
    /// New agent for a discrete action space.
    pub fn new(cfg: GpqConfig, obs_dim: usize, action_space: &Space, seed: u64) -> Result<Self> {
        Self::with_factory(cfg, obs_dim, action_space, seed, Box::new(default_factory))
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
            cfg,
            obs_dim,
            n_actions,
            models: Vec::new(),
            data_x: vec![VecDeque::new(); n_models],
            data_y: vec![VecDeque::new(); n_models],
            data_boot: vec![VecDeque::new(); n_models],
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
        self.data_y.iter().map(|d| d.len()).sum()
    }

    /// (model index, encoded input) of (s, a).
    fn encode(&self, s: &[f64], a: usize) -> (usize, Vec<f64>) {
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

    /// Posterior (mean, var) of q(s, a) for every action.
    pub fn q_posterior(&self, s: &[f64]) -> Result<Vec<(f64, f64)>> {
        if self.models.is_empty() {
            return Ok(vec![(0.0, self.cfg.signal_variance); self.n_actions]);
        }
        if self.models.len() == 1 {
            let x: Vec<f64> = (0..self.n_actions)
                .flat_map(|a| self.encode(s, a).1)
                .collect();
            let (m, v) = self.models[0].predict(&x)?;
            return Ok(m.into_iter().zip(v).collect());
        }
        (0..self.n_actions)
            .map(|a| {
                let (m, v) = self.models[a].predict(s)?;
                Ok((m[0], v[0]))
            })
            .collect()
    }

    fn mean_q(&self, s: &[f64]) -> Result<Vec<f64>> {
        Ok(self.q_posterior(s)?.into_iter().map(|(m, _)| m).collect())
    }

    /// One joint posterior draw of q(s, ·) over all actions.
    fn thompson(&mut self, s: &[f64]) -> Result<Vec<f64>> {
        if self.models.len() == 1 {
            let x: Vec<f64> = (0..self.n_actions)
                .flat_map(|a| self.encode(s, a).1)
                .collect();
            return self.models[0].sample_joint(&x, &mut self.rng);
        }
        let mut out = Vec::with_capacity(self.n_actions);
        for a in 0..self.n_actions {
            out.push(self.models[a].sample_joint(s, &mut self.rng)?[0]);
        }
        Ok(out)
    }

    fn policy_action(&mut self, s: &[f64], policy: Exploration) -> Result<usize> {
        if self.models.is_empty() {
            return Ok(self.rng.random_range(0..self.n_actions));
        }
        let scores = match policy {
            Exploration::Thompson => self.thompson(s)?,
            Exploration::Ucb { beta } => self
                .q_posterior(s)?
                .into_iter()
                .map(|(m, v)| m + beta * v.max(0.0).sqrt())
                .collect(),
            Exploration::EpsilonGreedy { start, end, steps } => {
                let eps = LinearSchedule {
                    start,
                    end,
                    fraction: 1.0,
                }
                .value(self.steps as f64 / steps as f64);
                if self.rng.random::<f64>() < eps {
                    return Ok(self.rng.random_range(0..self.n_actions));
                }
                self.mean_q(s)?
            }
        };
        Ok(argmax(&scores))
    }

    /// TD targets for the pending transitions that are ready; the rest stay pending. All
    /// bootstrap values of one flush come from one batched prediction per model.
    fn flush_pending(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.pending);
        let mut keep = Vec::new();
        // (transition, actions whose q(s', a) is needed: all for GP-Q, a' for GP-SARSA)
        let mut ready: Vec<(Pending, Vec<usize>)> = Vec::new();
        for p in pending {
            if p.terminated {
                ready.push((p, Vec::new()));
                continue;
            }
            match self.cfg.algorithm {
                Algorithm::Q => ready.push((p, (0..self.n_actions).collect())),
                Algorithm::Sarsa => {
                    let a2 = match (p.next_action, p.truncated) {
                        (Some(a2), _) => a2,
                        // truncated: no next action will be taken; draw one from the policy.
                        (None, true) => self.policy_action(&p.next_obs, self.cfg.exploration)?,
                        (None, false) => {
                            keep.push(p);
                            continue;
                        }
                    };
                    ready.push((p, vec![a2]));
                }
            }
        }
        let boots: Vec<Boot> = ready
            .iter()
            .map(|(p, acts)| Boot {
                reward: p.reward,
                next_obs: p.next_obs,
                acts: acts.clone(),
            })
            .collect();
        let ys = self.targets_of(&boots)?;
        let n_models = self.data_y.len();
        for (((p, _), y), boot) in ready.into_iter().zip(ys).zip(boots) {
            let (mi, z) = self.encode(&p.obs, p.action);
            self.data_x[mi].push_back(z);
            self.data_y[mi].push_back(y);
            self.data_boot[mi].push_back(boot);
            let cap = if n_models > 1 {
                self.cfg.budget.div_ceil(n_models)
            } else {
                self.cfg.budget
            };
            while self.data_y[mi].len() > cap {
                self.data_x[mi].pop_front();
                self.data_y[mi].pop_front();
                self.data_boot[mi].pop_front();
            }
        }
        self.pending = keep;
        Ok(())
    }

    /// TD targets `r + γ max_{a in acts} μ(s', a)` with one batched prediction per model.
    fn targets_of(&self, boots: &[Boot]) -> Result<Vec<f64>> {
        let n_models = self.data_y.len();
        let mut rows: Vec<Vec<f64>> = vec![Vec::new(); n_models];
        let mut slots: Vec<Vec<(usize, usize)>> = Vec::with_capacity(boots.len());
        let mut counts = vec![0usize; n_models];
        for b in boots {
            let mut sl = Vec::with_capacity(b.acts.len());
            for &a in &b.acts {
                let (mi, z) = self.encode(&b.next_obs, a);
                rows[mi].extend_from_slice(&z);
                sl.push((mi, counts[mi]));
                counts[mi] += 1;
            }
            slots.push(sl);
        }
        let mut means: Vec<Vec<f64>> = vec![Vec::new(); n_models];
        for mi in 0..n_models {
            if counts[mi] > 0 {
                means[mi] = if self.models.is_empty() {
                    vec![0.0; counts[mi]]
                } else {
                    self.models[mi].predict(&rows[mi])?.0
                };
            }
        }
        Ok(boots
            .iter()
            .zip(slots)
            .map(|(b, sl)| {
                if sl.is_empty() {
                    b.reward
                } else {
                    b.reward
                        + self.cfg.gamma
                            * sl.iter()
                                .map(|&(mi, r)| means[mi][r])
                                .fold(f64::NEG_INFINITY, f64::max)
                }
            })
            .collect())
    }

    /// Refit: `fit_epochs × fit_num_batches` warm-started Adam steps per model.
    fn refit(&mut self) -> Result<f64> {
        let dim = self.input_dim();
        let n_models = self.data_y.len();
        if self.models.is_empty() {
            for mi in 0..n_models {
                let x: Vec<f64> = self.data_x[mi].iter().flatten().copied().collect();
                let y: Vec<f64> = self.data_y[mi].iter().copied().collect();
                let seed = crate::seeding::derive_seed(self.seed, &format!("model{mi}"));
                self.models
                    .push((self.factory)(&self.cfg, dim, &x, &y, seed)?);
            }
        }
        // Minibatch plan per model: shuffled passes, without replacement within a pass.
        let mut plans: Vec<Vec<Vec<usize>>> = Vec::with_capacity(n_models);
        for mi in 0..n_models {
            let n = self.data_y[mi].len();
            let mut plan = Vec::new();
            if n > 0 {
                let b = self.cfg.fit_batch_size.min(n);
                let mut perm: Vec<usize> = (0..n).collect();
                let mut pos = n; // force a shuffle first
                for _ in 0..self.cfg.fit_epochs * self.cfg.fit_num_batches {
                    if pos + b > n {
                        perm.shuffle(&mut self.rng);
                        pos = 0;
                    }
                    plan.push(perm[pos..pos + b].to_vec());
                    pos += b;
                }
            }
            plans.push(plan);
        }
        if self.cfg.targets == TargetMode::Refit && self.refits > 0 {
            // fresh targets for every sample this refit uses, from the model before any step
            for (mi, plan) in plans.iter().enumerate() {
                let mut used: Vec<usize> = plan.iter().flatten().copied().collect();
                if self.cfg.model == ModelKind::Exact {
                    used = (0..self.data_y[mi].len()).collect();
                }
                used.sort_unstable();
                used.dedup();
                let boots: Vec<Boot> = used
                    .iter()
                    .map(|&i| self.data_boot[mi][i].clone())
                    .collect();
                let ys = self.targets_of(&boots)?;
                for (&i, y) in used.iter().zip(ys) {
                    self.data_y[mi][i] = y;
                }
            }
        }
        let mut total = 0.0;
        let mut count = 0usize;
        for (mi, plan) in plans.iter().enumerate() {
            let n = self.data_y[mi].len();
            if n == 0 {
                continue;
            }
            let x_all: Vec<f64> = self.data_x[mi].iter().flatten().copied().collect();
            let y_all: Vec<f64> = self.data_y[mi].iter().copied().collect();
            self.models[mi].data_changed(&x_all, &y_all)?;
            self.models[mi].set_lr(self.lr);
            let mut xb = Vec::new();
            let mut yb = Vec::new();
            for idx in plan {
                xb.clear();
                yb.clear();
                for &i in idx {
                    xb.extend_from_slice(&x_all[i * dim..(i + 1) * dim]);
                    yb.push(y_all[i]);
                }
                let obj = self.models[mi].step(&xb, &yb, n)?;
                if obj.is_finite() {
                    total += obj;
                    count += 1;
                }
            }
        }
        self.refits += 1;
        self.lr *= self.cfg.lr_decay;
        Ok(if count > 0 {
            total / count as f64
        } else {
            f64::NAN
        })
    }
}

fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}

#[derive(serde::Serialize, serde::Deserialize)]
struct GpqState {
    agent: String,
    config: GpqConfig,
    models: Vec<serde_json::Value>,
    steps: u64,
    refits: u64,
    lr: f64,
    frozen: bool,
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
        let a = match mode {
            Mode::Explore if self.steps < self.cfg.random_starts => {
                self.rng.random_range(0..self.n_actions)
            }
            Mode::Explore => self.policy_action(obs, self.cfg.exploration)?,
            Mode::Evaluate => match self.cfg.eval_exploration {
                None => self.policy_action(obs, self.cfg.exploration)?,
                Some(EvalPolicy::Thompson) => self.policy_action(obs, Exploration::Thompson)?,
                Some(EvalPolicy::Greedy) => {
                    if self.models.is_empty() {
                        self.rng.random_range(0..self.n_actions)
                    } else {
                        argmax(&self.mean_q(obs)?)
                    }
                }
            },
        };
        if mode == Mode::Explore && self.cfg.algorithm == Algorithm::Sarsa {
            // SARSA: the action actually taken completes the previous transition of this episode.
            if let Some(p) = self.pending.last_mut() {
                if p.next_action.is_none() && !p.terminated && !p.truncated {
                    p.next_action = Some(a);
                }
            }
        }
        Ok(Action::Discrete(a))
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
        if self.frozen
            || self.steps < self.cfg.random_starts
            || self.since_refit < self.cfg.batch_size
        {
            return Ok(Metrics::none());
        }
        self.since_refit = 0;
        self.flush_pending()?;
        if self.dataset_len() == 0 {
            return Ok(Metrics::none());
        }
        let lr = self.lr;
        let obj = self.refit()?;
        self.last_neg_elbo = obj;
        let mut m = Metrics {
            updated: true,
            values: Default::default(),
        }
        .with("lr", lr)
        .with("dataset", self.dataset_len() as f64)
        .with("refits", self.refits as f64);
        if obj.is_finite() {
            m = m.with("neg_elbo", obj);
        }
        Ok(m)
    }

    fn end_episode(&mut self, episode_return: f64) {
        if let Some(es) = self.cfg.early_stop {
            if episode_return >= es.threshold {
                self.good_streak += 1;
                if self.good_streak >= es.consecutive {
                    self.frozen = true;
                    self.pending.clear();
                }
            } else {
                self.good_streak = 0;
            }
        }
    }

    fn save(&self) -> Result<serde_json::Value> {
        let models = self
            .models
            .iter()
            .map(|m| m.save())
            .collect::<Result<Vec<_>>>()?;
        Ok(serde_json::to_value(GpqState {
            agent: "gpq".into(),
            config: self.cfg.clone(),
            models,
            steps: self.steps,
            refits: self.refits,
            lr: self.lr,
            frozen: self.frozen,
        })?)
    }

    fn load(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: GpqState = serde_json::from_value(state.clone())?;
        if s.agent != "gpq"
            || s.config.action_encoding != self.cfg.action_encoding
            || s.config.model != self.cfg.model
        {
            return Err(RlError::Checkpoint(
                "GP-Q checkpoint does not match this config".into(),
            ));
        }
        let dim = self.input_dim();
        self.models.clear();
        for (mi, v) in s.models.iter().enumerate() {
            let mut m: Box<dyn QModel> = match self.cfg.model {
                ModelKind::Exact => Box::new(ExactRbf::new(
                    dim,
                    self.cfg.lengthscale,
                    self.cfg.signal_variance,
                    self.cfg.noise_variance,
                )),
                _ => crate::gpq_models::build(
                    &self.cfg,
                    dim,
                    &[],
                    &[],
                    crate::seeding::derive_seed(self.seed, &format!("model{mi}")),
                )?,
            };
            m.load(v)?;
            self.models.push(m);
        }
        self.steps = s.steps;
        self.refits = s.refits;
        self.lr = s.lr;
        self.frozen = s.frozen;
        Ok(())
    }

    fn q_values(&self, obs: &Obs) -> Result<Option<Vec<(f64, f64)>>> {
        Ok(Some(self.q_posterior(obs)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn train_mc_samples_out_of_range_is_refused() {
        let bad = GpqConfig {
            model: ModelKind::Dgp,
            hidden_layers: 1,
            train_mc_samples: Some(0),
            ..GpqConfig::default()
        };
        match bad.validate() {
            Err(RlError::InvalidConfig { field, .. }) => assert_eq!(field, "gpq.train_mc_samples"),
            other => panic!("expected an InvalidConfig error, got {other:?}"),
        }
        let ok = GpqConfig {
            train_mc_samples: Some(1),
            ..bad
        };
        assert!(ok.validate().is_ok());
        for v in [0.0, -2.0, f64::INFINITY] {
            let bad = GpqConfig {
                output_signal_variance: Some(v),
                ..ok.clone()
            };
            match bad.validate() {
                Err(RlError::InvalidConfig { field, .. }) => {
                    assert_eq!(field, "gpq.output_signal_variance")
                }
                other => panic!("expected an InvalidConfig error, got {other:?}"),
            }
        }
        // the key parses from TOML and unknown keys are still refused
        let c: GpqConfig = toml::from_str("model = \"dgp\"\ntrain_mc_samples = 2").unwrap();
        assert_eq!(c.train_mc_samples, Some(2));
        assert!(toml::from_str::<GpqConfig>("train_samples = 2").is_err());
    }
}
