//! SAC's hyperparameters: Stable-Baselines3's `SAC.__init__` arguments with its defaults, and
//! the two value types RL-Zoo's `sac.yml` writes as strings (a learning-rate schedule
//! `"lin_7.3e-4"`, an entropy coefficient `"auto"` / `"auto_0.1"`).

use crate::error::{Result, RlError};

/// A learning rate as a function of SB3's `progress_remaining` (1 at the start of training,
/// 0 at `total_timesteps`).
///
/// In TOML a number is a constant and `"lin_<x>"` is RL-Zoo's linear schedule
/// (`rl_zoo3.utils.linear_schedule`: `progress_remaining · x`, from `x` down to 0).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "NumOrText", into = "NumOrText")]
pub enum Schedule {
    /// The same value throughout (SB3's `get_schedule_fn(float)`).
    Constant(f64),
    /// `progress_remaining · initial` (RL-Zoo's `lin_<initial>`).
    Linear {
        /// Value at the start.
        initial: f64,
    },
}

impl Schedule {
    /// The value at `progress_remaining` (SB3 `lr_schedule(progress_remaining)`; a negative
    /// progress, after `total_timesteps`, gives a negative linear value, as in SB3).
    pub fn value(&self, progress_remaining: f64) -> f64 {
        match *self {
            Schedule::Constant(v) => v,
            Schedule::Linear { initial } => progress_remaining * initial,
        }
    }
    /// The value at the start (`progress_remaining = 1`), what SB3 builds its optimisers with.
    pub fn initial(&self) -> f64 {
        self.value(1.0)
    }
}

/// SAC's entropy coefficient α (SB3 `ent_coef`).
///
/// In TOML: `"auto"` (learned, initial 1), `"auto_<x>"` (learned, initial `x`) or a number
/// (fixed; CSIL uses 0.01).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "NumOrText", into = "NumOrText")]
pub enum EntCoef {
    /// log α learned by Adam on `−log α · (log π + target_entropy)` (Haarnoja et al. 2018b,
    /// "Soft actor-critic algorithms and applications", section 5), starting at `initial`.
    Auto {
        /// Initial α (SB3 1.0).
        initial: f64,
    },
    /// A fixed α.
    Fixed(f64),
}

/// The serde form of [`Schedule`] and [`EntCoef`]: a number or a string.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum NumOrText {
    /// A number.
    Num(f64),
    /// A string (`"lin_7.3e-4"`, `"auto"`, `"auto_0.1"`).
    Text(String),
}

impl TryFrom<NumOrText> for Schedule {
    type Error = String;
    fn try_from(v: NumOrText) -> std::result::Result<Self, String> {
        match v {
            NumOrText::Num(x) => Ok(Schedule::Constant(x)),
            NumOrText::Text(t) => t
                .strip_prefix("lin_")
                .and_then(|x| x.parse::<f64>().ok())
                .map(|initial| Schedule::Linear { initial })
                .ok_or_else(|| format!("schedule {t:?}: expected a number or \"lin_<value>\"")),
        }
    }
}

impl From<Schedule> for NumOrText {
    fn from(s: Schedule) -> Self {
        match s {
            Schedule::Constant(x) => NumOrText::Num(x),
            Schedule::Linear { initial } => NumOrText::Text(format!("lin_{initial:e}")),
        }
    }
}

impl TryFrom<NumOrText> for EntCoef {
    type Error = String;
    fn try_from(v: NumOrText) -> std::result::Result<Self, String> {
        match v {
            NumOrText::Num(x) => Ok(EntCoef::Fixed(x)),
            NumOrText::Text(t) if t == "auto" => Ok(EntCoef::Auto { initial: 1.0 }),
            NumOrText::Text(t) => t
                .strip_prefix("auto_")
                .and_then(|x| x.parse::<f64>().ok())
                .map(|initial| EntCoef::Auto { initial })
                .ok_or_else(|| {
                    format!("ent_coef {t:?}: expected a number, \"auto\" or \"auto_<initial>\"")
                }),
        }
    }
}

impl From<EntCoef> for NumOrText {
    fn from(e: EntCoef) -> Self {
        match e {
            EntCoef::Fixed(x) => NumOrText::Num(x),
            EntCoef::Auto { initial: 1.0 } => NumOrText::Text("auto".into()),
            EntCoef::Auto { initial } => NumOrText::Text(format!("auto_{initial:e}")),
        }
    }
}

/// SAC hyperparameters; defaults are Stable-Baselines3's (`SAC.__init__`, `SACPolicy`), presets
/// hold RL-Zoo's `sac.yml`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Adam learning rate of the actor, the critics and log α (SB3 3e-4; Zoo Pendulum 1e-3,
    /// LunarLanderContinuous `"lin_7.3e-4"`). Updated at the start of every training call from
    /// `progress_remaining = 1 − num_timesteps / total_timesteps`.
    pub learning_rate: Schedule,
    /// Replay capacity (1e6).
    pub buffer_size: usize,
    /// Env steps of uniformly random actions before learning (100); training starts once
    /// `num_timesteps > learning_starts`.
    pub learning_starts: u64,
    /// Minibatch size (256).
    pub batch_size: usize,
    /// Polyak coefficient of the target critics (0.005).
    pub tau: f64,
    /// Discount (0.99).
    pub gamma: f64,
    /// Train after every rollout of this many env steps (1).
    pub train_freq: u64,
    /// Gradient steps per rollout; −1 = as many as env steps collected (1).
    pub gradient_steps: i64,
    /// Entropy coefficient (`"auto"`).
    pub ent_coef: EntCoef,
    /// Polyak update every this many gradient steps of a training call (1).
    pub target_update_interval: u64,
    /// Target entropy of the learned α; `None` = −dim(actions) (SB3 `"auto"`).
    pub target_entropy: Option<f64>,
    /// Generalized state-dependent exploration instead of the squashed Gaussian's independent
    /// noise (false).
    pub use_sde: bool,
    /// With gSDE: draw a new noise matrix every this many env steps within a rollout (−1: only
    /// at the start of each rollout).
    pub sde_sample_freq: i64,
    /// With gSDE: act with it instead of uniformly during the warm-up (false).
    pub use_sde_at_warmup: bool,
    /// With gSDE: initial value of every entry of the log-std matrix (SB3's `SACPolicy`
    /// default −3; Zoo MountainCarContinuous −3.67). Unused without gSDE.
    pub log_std_init: f64,
    /// Hidden widths of the actor and of each critic, ReLU (`[256, 256]`; at least one layer).
    pub net_arch: Vec<usize>,
    /// Number of critics; the minimum is used in the target and in the actor loss (2).
    pub n_critics: usize,
    /// Training budget in env steps (`learn(total_timesteps)`: the schedule's horizon; learning
    /// stops at the end of the rollout that reaches it). Default 1e6 (RL-Zoo's default).
    pub total_timesteps: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            learning_rate: Schedule::Constant(3e-4),
            buffer_size: 1_000_000,
            learning_starts: 100,
            batch_size: 256,
            tau: 0.005,
            gamma: 0.99,
            train_freq: 1,
            gradient_steps: 1,
            ent_coef: EntCoef::Auto { initial: 1.0 },
            target_update_interval: 1,
            target_entropy: None,
            use_sde: false,
            sde_sample_freq: -1,
            use_sde_at_warmup: false,
            log_std_init: -3.0,
            net_arch: vec![256, 256],
            n_critics: 2,
            total_timesteps: 1_000_000,
        }
    }
}

impl SacConfig {
    /// Check ranges; errors name the field (`sac.<field>`).
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("sac.{n}");
        let pos = |v: f64| v > 0.0 && v.is_finite();
        match self.learning_rate {
            Schedule::Constant(v) | Schedule::Linear { initial: v } if !pos(v) => {
                return Err(RlError::invalid(f("learning_rate"), v, "must be > 0"))
            }
            _ => {}
        }
        match self.ent_coef {
            EntCoef::Auto { initial: v } | EntCoef::Fixed(v) if !(v > 0.0 && v.is_finite()) => {
                return Err(RlError::invalid(f("ent_coef"), v, "must be > 0"))
            }
            _ => {}
        }
        for (n, v) in [
            ("buffer_size", self.buffer_size as u64),
            ("batch_size", self.batch_size as u64),
            ("train_freq", self.train_freq),
            ("target_update_interval", self.target_update_interval),
            ("n_critics", self.n_critics as u64),
            ("total_timesteps", self.total_timesteps),
        ] {
            if v == 0 {
                return Err(RlError::invalid(f(n), v, "must be >= 1"));
            }
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(RlError::invalid(f("tau"), self.tau, "must be in (0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(RlError::invalid(
                f("gamma"),
                self.gamma,
                "must be in [0, 1]",
            ));
        }
        if self.gradient_steps < -1 {
            return Err(RlError::invalid(
                f("gradient_steps"),
                self.gradient_steps,
                "must be >= -1",
            ));
        }
        if self.sde_sample_freq < -1 || self.sde_sample_freq == 0 {
            return Err(RlError::invalid(
                f("sde_sample_freq"),
                self.sde_sample_freq,
                "must be -1 (once per rollout) or >= 1",
            ));
        }
        if let Some(t) = self.target_entropy {
            if !t.is_finite() {
                return Err(RlError::invalid(f("target_entropy"), t, "must be finite"));
            }
        }
        if !self.log_std_init.is_finite() {
            return Err(RlError::invalid(
                f("log_std_init"),
                self.log_std_init,
                "must be finite",
            ));
        }
        if self.net_arch.is_empty() || self.net_arch.contains(&0) {
            return Err(RlError::invalid(
                f("net_arch"),
                format!("{:?}", self.net_arch),
                "needs at least one hidden layer, widths >= 1",
            ));
        }
        Ok(())
    }

    /// Env steps after which learning stops: `total_timesteps` rounded up to whole `train_freq`
    /// rollouts (SB3's `OffPolicyAlgorithm.learn` collects whole rollouts while
    /// `num_timesteps < total_timesteps`).
    pub fn learning_budget(&self) -> u64 {
        self.total_timesteps.div_ceil(self.train_freq.max(1)) * self.train_freq.max(1)
    }

    /// Gradient steps after a rollout (`−1`: the rollout's `train_freq` env steps).
    pub fn steps_per_rollout(&self) -> usize {
        if self.gradient_steps < 0 {
            self.train_freq as usize
        } else {
            self.gradient_steps as usize
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, serde::Serialize, PartialEq, Debug)]
    struct Wrap {
        lr: Schedule,
        ent: EntCoef,
    }

    #[test]
    fn zoo_strings_parse_and_round_trip() {
        let w: Wrap = toml::from_str("lr = \"lin_7.3e-4\"\nent = \"auto\"").unwrap();
        assert_eq!(w.lr, Schedule::Linear { initial: 7.3e-4 });
        assert_eq!(w.ent, EntCoef::Auto { initial: 1.0 });
        assert!((w.lr.value(0.5) - 3.65e-4).abs() < 1e-12);
        let w2: Wrap = toml::from_str(&toml::to_string(&w).unwrap()).unwrap();
        assert_eq!(w, w2);
        let w: Wrap = toml::from_str("lr = 1e-3\nent = \"auto_0.1\"").unwrap();
        assert_eq!(w.ent, EntCoef::Auto { initial: 0.1 });
        assert_eq!(w.lr.value(0.1), 1e-3);
        let w2: Wrap = toml::from_str(&toml::to_string(&w).unwrap()).unwrap();
        assert_eq!(w, w2);
        let w: Wrap = toml::from_str("lr = 1e-3\nent = 0.01").unwrap();
        assert_eq!(w.ent, EntCoef::Fixed(0.01));
        for bad in ["lr = \"lin_x\"\nent = 0.1", "lr = 1.0\nent = \"autox\""] {
            assert!(toml::from_str::<Wrap>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        let bad = |c: SacConfig| match c.validate() {
            Err(RlError::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = SacConfig::default;
        assert_eq!(bad(SacConfig { tau: 0.0, ..d() }), "sac.tau");
        assert_eq!(
            bad(SacConfig {
                net_arch: vec![],
                ..d()
            }),
            "sac.net_arch"
        );
        assert_eq!(
            bad(SacConfig {
                ent_coef: EntCoef::Fixed(-1.0),
                ..d()
            }),
            "sac.ent_coef"
        );
        assert_eq!(
            bad(SacConfig {
                sde_sample_freq: 0,
                ..d()
            }),
            "sac.sde_sample_freq"
        );
        assert_eq!(
            bad(SacConfig {
                learning_rate: Schedule::Linear { initial: f64::NAN },
                ..d()
            }),
            "sac.learning_rate"
        );
        d().validate().unwrap();
        let c = SacConfig {
            total_timesteps: 50_000,
            train_freq: 32,
            ..d()
        };
        assert_eq!(c.learning_budget(), 50_016);
    }
}
