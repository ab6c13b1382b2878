//! Running observation normalisation, as Stable-Baselines3's `VecNormalize` (`norm_obs=True`,
//! `norm_reward=False`): `clip((obs - mean) / sqrt(var + eps), -clip, clip)` with Welford /
//! Chan et al. parallel updates of `RunningMeanStd` (initial count 1e-4, mean 0, var 1), updated
//! on every `reset` and `step` while training, frozen for evaluation.
//!
//! Follows `stable_baselines3/common/vec_env/vec_normalize.py` and
//! `stable_baselines3/common/running_mean_std.py`.

use crate::core::{Action, Env, Obs, Space, Step};
use crate::error::{EnvError, Result};

/// Stable-Baselines3's `RunningMeanStd(epsilon=1e-4)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunningMeanStd {
    /// Running mean per dimension.
    pub mean: Vec<f64>,
    /// Running (population) variance per dimension.
    pub var: Vec<f64>,
    /// Number of samples seen (starts at 1e-4).
    pub count: f64,
}

impl RunningMeanStd {
    /// Mean 0, variance 1, count 1e-4 (SB3's defaults).
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Add one sample (`update_from_moments` with a batch of one: batch variance 0).
    pub fn update(&mut self, x: &[f64]) {
        let batch_count = 1.0;
        let tot = self.count + batch_count;
        for ((mean, var), &xi) in self.mean.iter_mut().zip(self.var.iter_mut()).zip(x) {
            let delta = xi - *mean;
            let new_mean = *mean + delta * batch_count / tot;
            let m_a = *var * self.count;
            let m_2 = m_a + delta * delta * self.count * batch_count / tot;
            *mean = new_mean;
            *var = m_2 / tot;
        }
        self.count = tot;
    }
}

/// Options of [`NormalizeObservation`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormalizeConfig {
    /// Clip normalised values to `[-clip, clip]` (SB3 `clip_obs`, default 10).
    pub clip: f64,
    /// Added to the variance before the square root (SB3 `epsilon`, default 1e-8).
    pub epsilon: f64,
    /// Dimensions left as they are (e.g. LunarLander's leg-contact flags, `[6, 7]`).
    pub skip: Vec<usize>,
}

impl Default for NormalizeConfig {
    fn default() -> Self {
        Self {
            clip: 10.0,
            epsilon: 1e-8,
            skip: Vec::new(),
        }
    }
}

impl NormalizeConfig {
    /// `clip > 0`, `epsilon >= 0`, skipped indices within `dim`.
    pub fn validate(&self, dim: usize) -> Result<()> {
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return Err(EnvError::InvalidOption {
                name: "clip",
                value: self.clip.to_string(),
                why: "must be positive".into(),
            });
        }
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return Err(EnvError::InvalidOption {
                name: "epsilon",
                value: self.epsilon.to_string(),
                why: "must be >= 0".into(),
            });
        }
        if let Some(&i) = self.skip.iter().find(|&&i| i >= dim) {
            return Err(EnvError::InvalidOption {
                name: "skip",
                value: i.to_string(),
                why: format!("index outside the observation (dimension {dim})"),
            });
        }
        Ok(())
    }
}

/// Normalise observations with running statistics (see the module docs). `set_training(false)`
/// freezes the statistics (SB3's `training = False`) for evaluation; copy them from the training
/// env with [`NormalizeObservation::stats`] / [`NormalizeObservation::set_stats`].
#[derive(Clone, Debug)]
pub struct NormalizeObservation<E> {
    env: E,
    config: NormalizeConfig,
    mask: Vec<bool>,
    rms: RunningMeanStd,
    training: bool,
}

impl<E: Env + Clone + 'static> NormalizeObservation<E> {
    /// Wrap `env`; errors on bad options (see [`NormalizeConfig::validate`]).
    pub fn new(env: E, config: NormalizeConfig) -> Result<Self> {
        let dim = env.observation_space().dim();
        config.validate(dim)?;
        let mut mask = vec![true; dim];
        for &i in &config.skip {
            mask[i] = false;
        }
        Ok(Self {
            env,
            config,
            mask,
            rms: RunningMeanStd::new(dim),
            training: true,
        })
    }
    /// Whether statistics are being updated.
    pub fn training(&self) -> bool {
        self.training
    }
    /// Update the statistics (`true`, the default) or freeze them (`false`).
    pub fn set_training(&mut self, training: bool) {
        self.training = training;
    }
    /// The running statistics.
    pub fn stats(&self) -> &RunningMeanStd {
        &self.rms
    }
    /// Replace the running statistics; errors on a dimension mismatch.
    pub fn set_stats(&mut self, rms: RunningMeanStd) -> Result<()> {
        if rms.mean.len() != self.mask.len() || rms.var.len() != self.mask.len() {
            return Err(EnvError::ShapeMismatch {
                what: "normalisation statistics",
                expected: self.mask.len(),
                got: rms.mean.len(),
            });
        }
        self.rms = rms;
        Ok(())
    }
    /// Normalise a raw observation with the current statistics.
    pub fn normalize(&self, raw: &Obs) -> Obs {
        let mut out = *raw;
        let c = self.config.clip;
        for (i, x) in out.iter_mut().enumerate() {
            if self.mask.get(i).copied().unwrap_or(false) {
                *x = ((*x - self.rms.mean[i]) / (self.rms.var[i] + self.config.epsilon).sqrt())
                    .clamp(-c, c);
            }
        }
        out
    }
    /// The raw (unnormalised) observation of the current state.
    pub fn raw_observe(&self) -> Obs {
        self.env.observe()
    }
    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.env
    }
    /// The wrapped env, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.env
    }
}

impl<E: Env + Clone + 'static> Env for NormalizeObservation<E> {
    fn id(&self) -> &str {
        self.env.id()
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let raw = self.env.reset(seed)?;
        if self.training {
            self.rms.update(&raw);
        }
        Ok(self.normalize(&raw))
    }
    fn step(&mut self, action: &Action) -> Result<Step> {
        let mut step = self.env.step(action)?;
        if self.training {
            self.rms.update(&step.obs);
        }
        step.obs = self.normalize(&step.obs);
        Ok(step)
    }
    /// The inner space with the normalised dimensions' bounds set to `[-clip, clip]`.
    fn observation_space(&self) -> Space {
        match self.env.observation_space() {
            Space::Box { mut low, mut high } => {
                for (i, &m) in self.mask.iter().enumerate() {
                    if m {
                        low[i] = -self.config.clip;
                        high[i] = self.config.clip;
                    }
                }
                Space::Box { low, high }
            }
            s => s,
        }
    }
    fn observe(&self) -> Obs {
        self.normalize(&self.env.observe())
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    forward_env!(env: action_space, state, set_state, render, dt, render_fps, max_episode_steps, rng_state);
}
