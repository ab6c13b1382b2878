//! Environments faithful to Gymnasium 1.x, for GP reinforcement learning and control.
//!
//! # Tour
//! - [`Env`]: Gymnasium's `reset(seed)` / `step(action)` with `terminated` vs `truncated`
//!   (truncation is never termination), spaces ([`Space`]), explicit states
//!   ([`Env::set_state`]), snapshots ([`Env::boxed_clone`]) and rendering ([`Env::render`]).
//! - [`make`] / [`list`]: Gymnasium names with the registered time limits ([`TimeLimit`]).
//! - [`classic`]: `CartPole-v1`, `Acrobot-v1`, `MountainCar-v0`, `MountainCarContinuous-v0`,
//!   `Pendulum-v1` (ported expression by expression, float32 where Gymnasium is float32, the
//!   starting states of `reset(seed)` drawn from NumPy's PCG64 stream via [`np_random`]), and
//!   `CartPoleSwingUp-v0` (continuous swing-up with dm_control's reward, for MPC) and
//!   `QubeSwingUp-v0` (the Quanser Qube-Servo 2 Furuta-pendulum swing-up).
//! - [`lunar_lander`]: `LunarLander-v3` on Box2D 2.3.0 (the C++ source Gymnasium runs, vendored).
//! - [`wrappers`]: time limit, SB3-style running observation normalisation, episode statistics.
//! - [`render`]: the shared drawing canvas and the GIF writer; [`mod@rollout`] and [`mod@policy`]: seeded
//!   rollouts with random or heuristic policies for the CLI.
//!
//! Each env's module documents its action and observation spaces, rewards, starting state,
//! episode end, arguments and version notes, following Gymnasium's docstrings, and names the
//! Gymnasium source file it ports (e.g. `gymnasium/envs/classic_control/cartpole.py`,
//! `gymnasium/envs/box2d/lunar_lander.py`). The integration tests in
//! `tests/classic_*.rs` replay whole Gymnasium episodes recorded by `tools/env_fixtures.py`.
//!
//! # Example
//! ```
//! use gprl_envs::{make, Action, Env};
//! let mut env = make("CartPole-v1")?;
//! let obs = env.reset(Some(42))?;
//! // Gymnasium: gym.make("CartPole-v1").reset(seed=42)[0][0] == 0.0273956 (float32)
//! assert!((obs[0] - 0.0273956).abs() < 1e-7);
//! let mut ret = 0.0;
//! loop {
//!     let step = env.step(&Action::Discrete(1))?;
//!     ret += step.reward;
//!     if step.terminated || step.truncated {
//!         break;
//!     }
//! }
//! assert!(ret > 5.0 && ret < 50.0); // pushing right only tips the pole over quickly
//! # Ok::<(), gprl_envs::EnvError>(())
//! ```
#![warn(missing_docs)]

#[macro_use]
mod forward;
pub mod classic;
pub mod core;
pub mod error;
pub mod lunar_lander;
pub mod np_random;
pub mod policy;
pub mod registry;
pub mod render;
pub mod rollout;
pub mod wrappers;

pub use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector, MAX_DIM};
pub use crate::error::{EnvError, Result};
pub use crate::np_random::RngState;
pub use crate::policy::{heuristic, Policy, PolicyKind};
pub use crate::registry::{list, make, make_unwrapped, EnvInfo};
pub use crate::rollout::{
    render_episode, rollout, rollout_with, EpisodeEnd, EpisodeSummary, RenderConfig, RenderReport,
    RolloutConfig, RolloutSummary, StepRecord,
};
pub use crate::wrappers::{EpisodeStatistics, NormalizeConfig, NormalizeObservation, TimeLimit};
