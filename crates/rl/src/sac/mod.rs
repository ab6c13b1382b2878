//! Soft actor-critic (Haarnoja et al. 2018, "Soft actor-critic: off-policy maximum entropy deep
//! reinforcement learning with a stochastic actor"; learned temperature: Haarnoja et al. 2018b,
//! "Soft actor-critic algorithms and applications") with Stable-Baselines3's semantics
//! (`stable_baselines3.SAC`, v2.9), read top to bottom:
//!
//! * acting ([`agent`]): uniformly random actions while `num_timesteps < learning_starts`
//!   (unless gSDE with `use_sde_at_warmup`), then a draw from the policy — the tanh-squashed
//!   Gaussian with independent noise, or gSDE's state-dependent noise `tanh(μ + z W)` with the
//!   noise matrix `W` redrawn at the start of every rollout and every `sde_sample_freq` steps;
//!   evaluation acts on the mode `tanh(μ)`. Actions live in `[−1, 1]` and are rescaled to the
//!   env's bounds (`unscale_action`); the buffer stores them rescaled back (`scale_action`);
//! * every env step (`observe`): store the transition (`done = terminated`, truncation
//!   bootstraps), `num_timesteps += 1`;
//! * after every rollout of `train_freq` steps once `num_timesteps > learning_starts`
//!   (`update`): the learning rates from the schedule at `progress_remaining`, then
//!   `gradient_steps` gradient steps ([`update`]) — the temperature, the twin critics on the
//!   soft target with the target critics' minimum, the actor against the updated critics, the
//!   Polyak update; learning stops at the end of the rollout that reaches `total_timesteps`.
//!
//! Split by role: [`config`] (hyperparameters, schedules, α), [`policy`] (the actor on
//! `gprl_nn`'s squashed-Gaussian and gSDE heads), [`critic`] (Q-networks, targets, Polyak),
//! [`losses`] (the three losses and the [`losses::SoftTerms`] seam for CSIL's extra terms),
//! [`update`] (one gradient step; its buffers in `workspace`), [`agent`] (the
//! [`crate::agent::Agent`]), [`io`] (checkpoints). The design notes and the line-by-line comparison with SB3 are in
//! `docs/design/sac.md`.
//!
//! ```
//! use gprl_rl::agent::{Agent, Mode};
//! use gprl_rl::sac::{Sac, SacConfig};
//! use gprl_envs::Env;
//! let mut env = gprl_envs::make("Pendulum-v1")?;
//! let cfg = SacConfig { net_arch: vec![16], batch_size: 8, learning_starts: 10, ..SacConfig::default() };
//! let mut agent = Sac::new(cfg, 3, &env.action_space(), 0)?;
//! let mut obs = env.reset(Some(0))?;
//! for _ in 0..20 {
//!     let action = agent.act(&obs, Mode::Explore)?;
//!     let step = env.step(&action)?;
//!     agent.observe(&gprl_rl::agent::Transition {
//!         obs, action, reward: step.reward, next_obs: step.obs,
//!         terminated: step.terminated, truncated: step.truncated,
//!     })?;
//!     agent.update()?;
//!     obs = step.obs;
//! }
//! assert_eq!(agent.n_updates(), 10); // one gradient step per env step after the warm-up
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod agent;
pub mod config;
pub mod critic;
pub mod io;
pub mod losses;
pub mod policy;
pub mod step;
pub mod update;

pub use agent::Sac;
pub use config::{EntCoef, SacConfig, Schedule};
pub use losses::{NoTerms, SoftTerms};
pub use step::{StepNoise, StepStats};

use crate::error::RlError;
use gprl_nn::NnError;

/// A network error inside SAC (shapes are fixed at construction, so only a corrupt checkpoint
/// or a bug reaches this).
pub(crate) fn nn_err(e: NnError) -> RlError {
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
        other => RlError::Checkpoint(format!("sac network: {other}")),
    }
}
