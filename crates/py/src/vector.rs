//! N copies of one environment stepped in one call, with Gymnasium 1.x's vector semantics
//! (`gymnasium.vector.SyncVectorEnv`, `autoreset_mode=NEXT_STEP`, its default).
//!
//! NEXT_STEP: the step on which a copy terminates or truncates returns that transition as it is;
//! the *next* `step` resets that copy (its action is ignored) and returns the reset observation
//! with reward 0, `terminated = truncated = false`. Each copy carries the registered time limit
//! ([`gprl_envs::make`]), as `gymnasium.make_vec` does.
//!
//! This module is plain Rust (no Python): the bindings (`bind::vector`) only move numpy buffers in
//! and out, so it is tested by `cargo test -p gprl-py` without an interpreter.

use gprl_envs::{Action, Env, EnvError, Space};

/// Errors of the vectorised stepper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VecEnvError {
    /// An error of one copy (names the copy).
    #[error("sub-environment {index}: {source}")]
    Env {
        /// Which copy.
        index: usize,
        /// Its error.
        source: EnvError,
    },
    /// A batch of the wrong size.
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        /// What had the wrong size.
        what: &'static str,
        /// Values required.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// `step` before the first `reset`.
    #[error("step called before reset: call reset first")]
    NeedsReset,
    /// A bad argument (zero copies, ...).
    #[error("{0}")]
    Invalid(String),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, VecEnvError>;

/// What one vectorised step wrote, per copy.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Observations, `[num_envs * obs_dim]` row-major.
    pub obs: Vec<f64>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Terminations.
    pub terminated: Vec<bool>,
    /// Truncations.
    pub truncated: Vec<bool>,
}

/// `num_envs` copies of one registered environment.
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    autoreset: Vec<bool>,
    started: bool,
    obs_dim: usize,
    action_space: Space,
}

impl VecEnv {
    /// `num_envs` copies of `name`, each with the time limit `max_episode_steps` (`None`: the
    /// registered one). Errors on an unknown name, zero copies or a zero limit.
    pub fn new(name: &str, num_envs: usize, max_episode_steps: Option<usize>) -> Result<Self> {
        if num_envs == 0 {
            return Err(VecEnvError::Invalid("num_envs must be at least 1".into()));
        }
        if num_envs > 1 << 20 {
            return Err(VecEnvError::Invalid(format!(
                "num_envs = {num_envs} is over the limit of 1048576 copies"
            )));
        }
        let mut envs: Vec<Box<dyn Env>> = Vec::with_capacity(num_envs);
        for index in 0..num_envs {
            let err = |source| VecEnvError::Env { index, source };
            let limit = match max_episode_steps {
                Some(l) => l,
                None => gprl_envs::registry::max_episode_steps(name).map_err(err)?,
            };
            let env = gprl_envs::make_unwrapped(name).map_err(err)?;
            envs.push(Box::new(
                gprl_envs::TimeLimit::new(env, limit).map_err(err)?,
            ));
        }
        let obs_dim = envs[0].observation_space().dim();
        let action_space = envs[0].action_space();
        Ok(Self {
            envs,
            autoreset: vec![false; num_envs],
            started: false,
            obs_dim,
            action_space,
        })
    }

    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Observation dimension of one copy.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The first copy (for spaces, `dt`, rendering).
    pub fn first(&self) -> &dyn Env {
        self.envs[0].as_ref()
    }

    /// All copies, for rendering.
    pub fn envs(&self) -> &[Box<dyn Env>] {
        &self.envs
    }

    /// The action space of one copy.
    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// Reset every copy; `seeds[i]` reseeds copy `i` (`None` continues its stream). Returns the
    /// observations `[num_envs * obs_dim]`.
    pub fn reset(&mut self, seeds: &[Option<u64>]) -> Result<Vec<f64>> {
        if seeds.len() != self.envs.len() {
            return Err(VecEnvError::Shape {
                what: "seeds",
                expected: self.envs.len(),
                got: seeds.len(),
            });
        }
        let mut obs = Vec::with_capacity(self.envs.len() * self.obs_dim);
        for (index, (env, seed)) in self.envs.iter_mut().zip(seeds).enumerate() {
            let o = env
                .reset(*seed)
                .map_err(|source| VecEnvError::Env { index, source })?;
            obs.extend_from_slice(&o);
        }
        self.autoreset.iter_mut().for_each(|a| *a = false);
        self.started = true;
        Ok(obs)
    }

    /// Step every copy with `actions[i]`, NEXT_STEP autoreset. Every action is checked against
    /// the action space before any copy moves, so an error leaves all copies as they were.
    pub fn step(&mut self, actions: &[Action]) -> Result<Batch> {
        if !self.started {
            return Err(VecEnvError::NeedsReset);
        }
        if actions.len() != self.envs.len() {
            return Err(VecEnvError::Shape {
                what: "actions",
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        for (index, a) in actions.iter().enumerate() {
            if !self.autoreset[index] {
                self.action_space
                    .check(a)
                    .map_err(|source| VecEnvError::Env { index, source })?;
            }
        }
        let n = self.envs.len();
        let mut out = Batch {
            obs: Vec::with_capacity(n * self.obs_dim),
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
        };
        for (index, (env, a)) in self.envs.iter_mut().zip(actions).enumerate() {
            let err = |source| VecEnvError::Env { index, source };
            if self.autoreset[index] {
                let o = env.reset(None).map_err(err)?;
                out.obs.extend_from_slice(&o);
                self.autoreset[index] = false;
            } else {
                let s = env.step(a).map_err(err)?;
                out.obs.extend_from_slice(&s.obs);
                out.rewards[index] = s.reward;
                out.terminated[index] = s.terminated;
                out.truncated[index] = s.truncated;
                self.autoreset[index] = s.terminated || s.truncated;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_step_autoreset_matches_a_single_env() {
        let mut v = VecEnv::new("CartPole-v1", 2, None).unwrap();
        let mut single = gprl_envs::make("CartPole-v1").unwrap();
        let o = v.reset(&[Some(3), Some(4)]).unwrap();
        let s0 = single.reset(Some(3)).unwrap();
        assert_eq!(&o[..4], &s0[..]);
        let push = [Action::Discrete(1), Action::Discrete(1)];
        let mut ended_at = None;
        for t in 0..200 {
            let b = v.step(&push).unwrap();
            if let Some(e) = ended_at {
                assert_eq!(t, e + 1);
                // the step after the end: reset observation (stream continued), reward 0
                let r = single.reset(None).unwrap();
                assert_eq!(&b.obs[..4], &r[..]);
                assert_eq!(
                    (b.rewards[0], b.terminated[0], b.truncated[0]),
                    (0.0, false, false)
                );
                return;
            }
            let s = single.step(&push[0]).unwrap();
            assert_eq!(&b.obs[..4], &s.obs[..]);
            assert_eq!(b.rewards[0], s.reward);
            if b.terminated[0] {
                ended_at = Some(t);
            }
        }
        panic!("pushing right never tipped the pole");
    }

    #[test]
    fn bad_batches_are_refused_before_any_copy_moves() {
        let mut v = VecEnv::new("CartPole-v1", 2, None).unwrap();
        assert_eq!(
            v.step(&[Action::Discrete(0); 2]),
            Err(VecEnvError::NeedsReset)
        );
        v.reset(&[Some(0), Some(1)]).unwrap();
        assert!(matches!(
            v.step(&[Action::Discrete(0)]),
            Err(VecEnvError::Shape { .. })
        ));
        let before: Vec<Vec<f64>> = v.envs().iter().map(|e| e.state()).collect();
        let err = v
            .step(&[Action::Discrete(0), Action::Discrete(7)])
            .unwrap_err();
        assert!(err.to_string().contains("sub-environment 1"), "{err}");
        let after: Vec<Vec<f64>> = v.envs().iter().map(|e| e.state()).collect();
        assert_eq!(before, after);
        assert!(VecEnv::new("CartPole-v1", 0, None).is_err());
        assert!(VecEnv::new("NoSuchEnv-v0", 2, None).is_err());
    }
}
