//! Gymnasium's `RecordEpisodeStatistics` wrapper (`gymnasium/wrappers/common.py`).

use std::collections::VecDeque;

use crate::core::{Action, Env, Obs, Step};
use crate::error::Result;

/// Return and length of one finished episode.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeStats {
    /// Sum of rewards (undiscounted).
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// Number of steps.
    pub length: usize,
    /// Whether it ended by termination (otherwise by truncation).
    pub terminated: bool,
}

/// Record each episode's return and length (Gymnasium's `RecordEpisodeStatistics`, keeping the
/// last `buffer_length` episodes, 100 by default).
#[derive(Clone, Debug)]
pub struct EpisodeStatistics<E> {
    env: E,
    episode_return: f64,
    length: usize,
    buffer_length: usize,
    recent: VecDeque<EpisodeStats>,
    episodes: usize,
}

impl<E: Env + Clone + 'static> EpisodeStatistics<E> {
    /// Wrap `env`, remembering the last 100 episodes.
    pub fn new(env: E) -> Self {
        Self::with_buffer(env, 100)
    }
    /// Wrap `env`, remembering the last `buffer_length` (at least 1) episodes.
    pub fn with_buffer(env: E, buffer_length: usize) -> Self {
        Self {
            env,
            episode_return: 0.0,
            length: 0,
            buffer_length: buffer_length.max(1),
            recent: VecDeque::new(),
            episodes: 0,
        }
    }
    /// The episode that finished most recently.
    pub fn last_episode(&self) -> Option<EpisodeStats> {
        self.recent.back().copied()
    }
    /// The last finished episodes, oldest first.
    pub fn recent(&self) -> impl Iterator<Item = &EpisodeStats> {
        self.recent.iter()
    }
    /// How many episodes have finished.
    pub fn episodes(&self) -> usize {
        self.episodes
    }
    /// Return and length of the episode in progress.
    pub fn current(&self) -> (f64, usize) {
        (self.episode_return, self.length)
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

impl<E: Env + Clone + 'static> Env for EpisodeStatistics<E> {
    fn id(&self) -> &str {
        self.env.id()
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let obs = self.env.reset(seed)?;
        self.episode_return = 0.0;
        self.length = 0;
        Ok(obs)
    }
    fn step(&mut self, action: &Action) -> Result<Step> {
        let step = self.env.step(action)?;
        self.episode_return += step.reward;
        self.length += 1;
        if step.terminated || step.truncated {
            if self.recent.len() == self.buffer_length {
                self.recent.pop_front();
            }
            self.recent.push_back(EpisodeStats {
                episode_return: self.episode_return,
                length: self.length,
                terminated: step.terminated,
            });
            self.episodes += 1;
        }
        Ok(step)
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    forward_env!(env: observation_space, action_space, state, set_state, observe, render, dt, render_fps, max_episode_steps, rng_state);
}
