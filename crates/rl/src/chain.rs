//! A tiny deterministic chain MDP for tests and doctests (not a Gymnasium environment).
//!
//! States 0..n−1, start at 1 (or 0 when n = 1 is impossible: n >= 2 is required). Action 0 moves
//! left, 1 moves right. Moving left from state 0 ends the episode with reward `trap` (a myopic
//! temptation); reaching state n−1 ends it with reward 1; every other step gives 0. Truncation at
//! `max_steps`. Observation: `[s / (n − 1)]`. The optimal policy always moves right.

use gprl_envs::{Action, Env, EnvError, Frame, Obs, Space, Step};

/// The chain MDP.
#[derive(Clone, Debug)]
pub struct ChainEnv {
    n: usize,
    trap: f64,
    max_steps: usize,
    s: usize,
    t: usize,
    done: bool,
}

impl ChainEnv {
    /// New chain of `n >= 2` states.
    pub fn new(n: usize, trap: f64, max_steps: usize) -> Self {
        Self {
            n: n.max(2),
            trap,
            max_steps: max_steps.max(1),
            s: 1.min(n - 1),
            t: 0,
            done: true,
        }
    }
    fn obs_of(&self) -> Obs {
        Obs::from([self.s as f64 / (self.n - 1) as f64])
    }
}

impl Env for ChainEnv {
    fn id(&self) -> &str {
        "Chain-v0"
    }
    fn reset(&mut self, _seed: Option<u64>) -> gprl_envs::Result<Obs> {
        self.s = 1.min(self.n - 1);
        self.t = 0;
        self.done = false;
        Ok(self.obs_of())
    }
    fn step(&mut self, action: &Action) -> gprl_envs::Result<Step> {
        if self.done {
            return Err(EnvError::NeedsReset {
                when: "after the episode ended",
            });
        }
        let a = match action {
            Action::Discrete(a) if *a < 2 => *a,
            other => {
                return Err(EnvError::InvalidAction {
                    action: format!("{other:?}"),
                    space: "Discrete(2)".into(),
                })
            }
        };
        self.t += 1;
        let (reward, terminated) = if a == 0 {
            if self.s == 0 {
                (self.trap, true)
            } else {
                self.s -= 1;
                (0.0, false)
            }
        } else {
            self.s += 1;
            if self.s == self.n - 1 {
                (1.0, true)
            } else {
                (0.0, false)
            }
        };
        let truncated = !terminated && self.t >= self.max_steps;
        self.done = terminated || truncated;
        Ok(Step {
            obs: self.obs_of(),
            reward,
            terminated,
            truncated,
        })
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![0.0],
            high: vec![1.0],
        }
    }
    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }
    fn state(&self) -> Vec<f64> {
        vec![self.s as f64]
    }
    fn set_state(&mut self, state: &[f64]) -> gprl_envs::Result<()> {
        if state.len() != 1 {
            return Err(EnvError::ShapeMismatch {
                what: "chain state",
                expected: 1,
                got: state.len(),
            });
        }
        self.s = (state[0].max(0.0) as usize).min(self.n - 1);
        Ok(())
    }
    fn observe(&self) -> Obs {
        self.obs_of()
    }
    fn render(&self) -> Frame {
        let width = self.n as u32;
        let mut rgb = vec![0u8; self.n * 3];
        rgb[self.s * 3] = 255;
        Frame {
            width,
            height: 1,
            rgb,
        }
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    fn dt(&self) -> f64 {
        1.0
    }
}
