//! Gymnasium's `TimeLimit` wrapper (`gymnasium/wrappers/common.py`).

use crate::core::{Action, Env, Obs, Step};
use crate::error::{EnvError, Result};

/// Truncate episodes after `max_episode_steps` steps (Gymnasium's `TimeLimit`, applied by
/// `gymnasium.make` with the registered limit). Truncation is never termination: a step can be
/// both terminated and truncated (when the goal is reached on the last allowed step), as in
/// Gymnasium. Stepping after a truncation is [`EnvError::NeedsReset`].
#[derive(Clone, Debug)]
pub struct TimeLimit<E> {
    env: E,
    max_episode_steps: usize,
    elapsed: usize,
    truncated: bool,
}

impl<E: Env + Clone + 'static> TimeLimit<E> {
    /// Wrap `env`; errors if `max_episode_steps` is 0.
    pub fn new(env: E, max_episode_steps: usize) -> Result<Self> {
        if max_episode_steps == 0 {
            return Err(EnvError::InvalidOption {
                name: "max_episode_steps",
                value: "0".into(),
                why: "must be at least 1".into(),
            });
        }
        Ok(Self {
            env,
            max_episode_steps,
            elapsed: 0,
            truncated: false,
        })
    }
    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed
    }
    /// Set the step counter (e.g. to resume a snapshot mid-episode).
    pub fn set_elapsed_steps(&mut self, n: usize) {
        self.elapsed = n;
        self.truncated = n >= self.max_episode_steps;
    }
    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.env
    }
    /// The wrapped env, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.env
    }
    /// Unwrap.
    pub fn into_inner(self) -> E {
        self.env
    }
}

impl<E: Env + Clone + 'static> Env for TimeLimit<E> {
    fn id(&self) -> &str {
        self.env.id()
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let obs = self.env.reset(seed)?;
        self.elapsed = 0;
        self.truncated = false;
        Ok(obs)
    }
    fn step(&mut self, action: &Action) -> Result<Step> {
        if self.truncated {
            self.env.action_space().check(action)?;
            return Err(EnvError::NeedsReset {
                when: "after the episode was truncated",
            });
        }
        let mut step = self.env.step(action)?;
        self.elapsed += 1;
        if self.elapsed >= self.max_episode_steps {
            step.truncated = true;
            self.truncated = true;
        }
        Ok(step)
    }
    /// Sets the inner env's state; the step counter is kept (reset it with
    /// [`TimeLimit::set_elapsed_steps`]).
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.max_episode_steps)
    }
    forward_env!(env: observation_space, action_space, state, set_state, observe, render, dt, render_fps, rng_state);
}
