//! The registry: Gymnasium names to environments, with the registered time limits
//! (`gymnasium/envs/__init__.py`).

use crate::classic::{
    Acrobot, CartPole, CartPoleSwingUp, ContinuousMountainCar, MountainCar, Pendulum, QubeSwingUp,
};
use crate::core::{Action, Env, Obs, Space, Step};
use crate::error::{EnvError, Result};
use crate::lunar_lander::{LunarLander, LunarLanderConfig};
use crate::wrappers::TimeLimit;

/// One registered environment, as `gprl env list` shows it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EnvInfo {
    /// Registered name, e.g. `"CartPole-v1"`.
    pub name: String,
    /// Observation space (in JSON, infinite bounds are the strings `"inf"` / `"-inf"`).
    #[serde(serialize_with = "ser_space")]
    pub observation_space: Space,
    /// Action space (as `observation_space`).
    #[serde(serialize_with = "ser_space")]
    pub action_space: Space,
    /// Time limit applied by [`make`] (Gymnasium's `max_episode_steps`).
    pub max_episode_steps: usize,
    /// Seconds per step.
    pub dt: f64,
    /// Whether this is a port of a Gymnasium env (`false`: gprl's own).
    pub gymnasium: bool,
}

/// A bound as JSON can hold it: a number, or `"inf"` / `"-inf"` / `"nan"`.
#[derive(serde::Serialize)]
#[serde(untagged)]
enum JsonBound {
    Num(f64),
    Text(&'static str),
}

fn json_bounds(v: &[f64]) -> Vec<JsonBound> {
    v.iter()
        .map(|&x| match x {
            x if x.is_finite() => JsonBound::Num(x),
            x if x == f64::INFINITY => JsonBound::Text("inf"),
            x if x == f64::NEG_INFINITY => JsonBound::Text("-inf"),
            _ => JsonBound::Text("nan"),
        })
        .collect()
}

/// [`Space`]'s serde form (`{"type": "box", "low": [...], "high": [...]}`) with infinite bounds as strings.
fn ser_space<S: serde::Serializer>(space: &Space, s: S) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(None)?;
    match space {
        Space::Discrete { n } => {
            m.serialize_entry("type", "discrete")?;
            m.serialize_entry("n", n)?;
        }
        Space::Box { low, high } => {
            m.serialize_entry("type", "box")?;
            m.serialize_entry("low", &json_bounds(low))?;
            m.serialize_entry("high", &json_bounds(high))?;
        }
    }
    m.end()
}

struct Entry {
    name: &'static str,
    max_episode_steps: usize,
    gymnasium: bool,
    build: fn() -> Result<Box<dyn Env>>,
}

fn entries() -> Vec<Entry> {
    fn boxed<E: Env + 'static>(e: E) -> Result<Box<dyn Env>> {
        Ok(Box::new(e))
    }
    vec![
        Entry {
            name: "CartPole-v1",
            max_episode_steps: 500,
            gymnasium: true,
            build: || boxed(CartPole::new()),
        },
        Entry {
            name: "Acrobot-v1",
            max_episode_steps: 500,
            gymnasium: true,
            build: || boxed(Acrobot::new()),
        },
        Entry {
            name: "MountainCar-v0",
            max_episode_steps: 200,
            gymnasium: true,
            build: || boxed(MountainCar::new()),
        },
        Entry {
            name: "MountainCarContinuous-v0",
            max_episode_steps: 999,
            gymnasium: true,
            build: || boxed(ContinuousMountainCar::new()),
        },
        Entry {
            name: "Pendulum-v1",
            max_episode_steps: 200,
            gymnasium: true,
            build: || boxed(Pendulum::default()),
        },
        Entry {
            name: "LunarLander-v3",
            max_episode_steps: 1000,
            gymnasium: true,
            build: || boxed(LunarLander::new(LunarLanderConfig::default())?),
        },
        Entry {
            name: "LunarLanderContinuous-v3",
            max_episode_steps: 1000,
            gymnasium: true,
            build: || {
                let env = LunarLander::new(LunarLanderConfig {
                    continuous: true,
                    ..LunarLanderConfig::default()
                })?;
                boxed(Registered {
                    env: Box::new(env),
                    id: "LunarLanderContinuous-v3",
                })
            },
        },
        Entry {
            name: "CartPoleSwingUp-v0",
            max_episode_steps: 500,
            gymnasium: false,
            build: || boxed(CartPoleSwingUp::default()),
        },
        Entry {
            name: "QubeSwingUp-v0",
            max_episode_steps: 250,
            gymnasium: false,
            build: || boxed(QubeSwingUp::default()),
        },
    ]
}

/// Registered names, in [`list`] order.
pub fn names() -> Vec<&'static str> {
    entries().iter().map(|e| e.name).collect()
}

/// The env without its time limit (Gymnasium's `env.unwrapped`). Errors on an unknown name.
pub fn make_unwrapped(name: &str) -> Result<Box<dyn Env>> {
    let entry = find(name)?;
    (entry.build)()
}

/// `gymnasium.make(name)`: the env wrapped in [`TimeLimit`] with the registered limit
/// (CartPole-v1 500, Acrobot-v1 500, MountainCar-v0 200, MountainCarContinuous-v0 999,
/// Pendulum-v1 200, LunarLander-v3 1000, LunarLanderContinuous-v3 1000, CartPoleSwingUp-v0 500,
/// QubeSwingUp-v0 250).
/// Errors with [`EnvError::UnknownEnv`] on an unknown name.
pub fn make(name: &str) -> Result<Box<dyn Env>> {
    let entry = find(name)?;
    let env = (entry.build)()?;
    Ok(Box::new(TimeLimit::new(env, entry.max_episode_steps)?))
}

/// The registered time limit of `name`.
pub fn max_episode_steps(name: &str) -> Result<usize> {
    Ok(find(name)?.max_episode_steps)
}

/// Every registered env with its spaces and limit.
pub fn list() -> Vec<EnvInfo> {
    entries()
        .into_iter()
        .filter_map(|e| {
            let env = (e.build)().ok()?;
            Some(EnvInfo {
                name: e.name.to_string(),
                observation_space: env.observation_space(),
                action_space: env.action_space(),
                max_episode_steps: e.max_episode_steps,
                dt: env.dt(),
                gymnasium: e.gymnasium,
            })
        })
        .collect()
}

fn find(name: &str) -> Result<Entry> {
    let all = entries();
    let known = all.iter().map(|e| e.name).collect::<Vec<_>>().join(", ");
    all.into_iter()
        .find(|e| e.name == name)
        .ok_or(EnvError::UnknownEnv {
            name: name.to_string(),
            known,
        })
}

/// An env under its registered name (Gymnasium registers `LunarLanderContinuous-v3` as
/// `LunarLander(continuous=True)`; this makes `id()` report the registered name).
#[derive(Clone)]
struct Registered {
    env: Box<dyn Env>,
    id: &'static str,
}

impl Env for Registered {
    fn id(&self) -> &str {
        self.id
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        self.env.reset(seed)
    }
    fn step(&mut self, action: &Action) -> Result<Step> {
        self.env.step(action)
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    forward_env!(env: observation_space, action_space, state, set_state, observe, render, dt, render_fps, max_episode_steps, rng_state);
}
