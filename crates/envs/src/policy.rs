//! Simple policies for rollouts: uniformly random over the action space (seeded), and a
//! hand-written heuristic per env (Gymnasium's `heuristic` for LunarLander,
//! [`crate::lunar_lander::heuristic`]; simple controllers, documented on each env, for the
//! classic ones).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::core::{Action, Obs, Space};
use crate::error::{EnvError, Result};

/// Which policy a rollout uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// Uniform over the action space ([`Space::sample`]).
    Random,
    /// The env's heuristic controller ([`heuristic`]).
    Heuristic,
}

impl std::str::FromStr for PolicyKind {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "random" => Ok(Self::Random),
            "heuristic" => Ok(Self::Heuristic),
            _ => Err(EnvError::InvalidOption {
                name: "policy",
                value: s.into(),
                why: "expected random or heuristic".into(),
            }),
        }
    }
}

/// The heuristic controller for `env_id` (the registered name). Errors if the env has none.
pub fn heuristic(env_id: &str, obs: &[f64]) -> Result<Action> {
    use crate::classic::*;
    let need = match env_id {
        "CartPole-v1" => 4,
        "Acrobot-v1" => 6,
        "MountainCar-v0" | "MountainCarContinuous-v0" => 2,
        "Pendulum-v1" => 3,
        "CartPoleSwingUp-v0" => 5,
        "LunarLander-v3" | "LunarLanderContinuous-v3" => 8,
        _ => 0,
    };
    if obs.len() < need {
        return Err(EnvError::ShapeMismatch {
            what: "observation",
            expected: need,
            got: obs.len(),
        });
    }
    Ok(match env_id {
        "CartPole-v1" => CartPole::heuristic(obs),
        "Acrobot-v1" => Acrobot::heuristic(obs),
        "MountainCar-v0" => MountainCar::heuristic(obs),
        "MountainCarContinuous-v0" => ContinuousMountainCar::heuristic(obs),
        "Pendulum-v1" => Pendulum::heuristic(obs),
        "CartPoleSwingUp-v0" => CartPoleSwingUp::heuristic(obs),
        "LunarLander-v3" => crate::lunar_lander::heuristic(obs, false),
        "LunarLanderContinuous-v3" => crate::lunar_lander::heuristic(obs, true),
        _ => {
            return Err(EnvError::InvalidOption {
                name: "policy",
                value: "heuristic".into(),
                why: format!("no heuristic controller for {env_id}"),
            })
        }
    })
}

/// A policy bound to an env: `act(obs)` gives the next action.
#[derive(Clone, Debug)]
pub struct Policy {
    kind: PolicyKind,
    env_id: String,
    space: Space,
    rng: ChaCha8Rng,
}

impl Policy {
    /// A policy for env `env_id` with action space `space`; the random policy's stream is
    /// `ChaCha8Rng::seed_from_u64(seed)`. Errors if a heuristic is asked for an env without one.
    pub fn new(kind: PolicyKind, env_id: &str, space: Space, seed: u64) -> Result<Self> {
        if kind == PolicyKind::Heuristic {
            let probe = vec![0.0; crate::core::MAX_DIM];
            heuristic(env_id, &probe)?;
        }
        Ok(Self {
            kind,
            env_id: env_id.to_string(),
            space,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }
    /// The next action for observation `obs`.
    pub fn act(&mut self, obs: &Obs) -> Result<Action> {
        match self.kind {
            PolicyKind::Random => Ok(self.space.sample(&mut self.rng)),
            PolicyKind::Heuristic => heuristic(&self.env_id, obs),
        }
    }
}
