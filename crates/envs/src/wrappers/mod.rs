//! Wrappers: [`TimeLimit`] (Gymnasium's), [`NormalizeObservation`] (Stable-Baselines3's
//! `VecNormalize` observation part, with a per-dimension opt-out) and [`EpisodeStatistics`]
//! (Gymnasium's `RecordEpisodeStatistics`).
//!
//! Each wraps any `E: Env + Clone` (including `Box<dyn Env>`) and is itself an [`Env`], so they
//! stack: `EpisodeStatistics::new(NormalizeObservation::new(make("CartPole-v1")?, ...))`.

mod episode_stats;
mod normalize;
mod time_limit;

pub use episode_stats::{EpisodeStatistics, EpisodeStats};
pub use normalize::{NormalizeConfig, NormalizeObservation, RunningMeanStd};
pub use time_limit::TimeLimit;

use crate::core::{Action, Env, Frame, Obs, Space, Step};
use crate::error::Result;

/// A boxed env is an env (so wrappers can hold `Box<dyn Env>`).
impl Env for Box<dyn Env> {
    fn id(&self) -> &str {
        (**self).id()
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        (**self).reset(seed)
    }
    fn step(&mut self, action: &Action) -> Result<Step> {
        (**self).step(action)
    }
    fn observation_space(&self) -> Space {
        (**self).observation_space()
    }
    fn action_space(&self) -> Space {
        (**self).action_space()
    }
    fn state(&self) -> Vec<f64> {
        (**self).state()
    }
    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        (**self).set_state(state)
    }
    fn observe(&self) -> Obs {
        (**self).observe()
    }
    fn render(&self) -> Frame {
        (**self).render()
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        (**self).boxed_clone()
    }
    fn dt(&self) -> f64 {
        (**self).dt()
    }
    fn render_fps(&self) -> f64 {
        (**self).render_fps()
    }
    fn max_episode_steps(&self) -> Option<usize> {
        (**self).max_episode_steps()
    }
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        (**self).rng_state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        (**self).set_rng_state(s)
    }
}
