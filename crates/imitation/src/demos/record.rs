//! Recording demonstrations from an expert, and gprl's default experts per task:
//!
//! * **Pendulum-v1**: model predictive control on the true dynamics (gprl-control's
//!   [`Planner`] on [`EnvDynamics`] snapshots of the plant): iCEM with a GP (SE, 1 s) action
//!   prior, K = 128 samples, horizon H = 40, 50 warm-start iterations — about 0.6 ms per planning
//!   step on one core, −132 mean return over seeds 0–9 (a swing-up from every start);
//! * **MountainCarContinuous-v0**, **LunarLanderContinuous-v3**: a trained SAC actor
//!   ([`SacActorExpert`], the deterministic mode), read from a SAC run folder, its
//!   `checkpoint.json`, or an actor file ([`SacActorFile`], the small committed form under
//!   `crates/imitation/experts/`).

use super::format::{unscale, Demonstrations, Episode};
use crate::error::{ImitationError, Result};
use gprl_control::dynamics::EnvDynamics;
use gprl_control::mpc::{PlanConfig, Planner};
use gprl_control::priors::PriorKind;
use gprl_control::Method;
use gprl_envs::{Action, Env, Space, Vector};
use gprl_rl::sac::policy::Actor;
use std::path::Path;

/// A demonstrator: acts on the plant's current state (it may look at the plant itself, e.g. to
/// plan on snapshots of it).
pub trait Expert {
    /// A short description written into the file's `expert` field.
    fn describe(&self) -> String;
    /// Called after each reset with the episode's seed.
    fn begin_episode(&mut self, env: &dyn Env, seed: u64) -> Result<()>;
    /// The action (environment units) at the plant's current state with observation `obs`.
    fn act(&mut self, env: &dyn Env, obs: &[f64]) -> Result<Vec<f64>>;
}

fn ctl(e: gprl_control::ControlError) -> ImitationError {
    ImitationError::Expert(e.to_string())
}

/// MPC on the true model (see the module docs for the defaults).
pub struct MpcExpert {
    cfg: PlanConfig,
    planner: Option<Planner>,
}

impl MpcExpert {
    /// The default Pendulum expert: iCEM, GP-SE prior (1 s), K = 128, H = 40.
    pub fn pendulum() -> Self {
        let mut cfg = PlanConfig::new("Pendulum-v1", Method::Icem, PriorKind::GpSe);
        cfg.prior.lengthscale = 1.0;
        cfg.samples = 128;
        cfg.horizon = 40;
        Self { cfg, planner: None }
    }
}

impl Expert for MpcExpert {
    fn describe(&self) -> String {
        format!(
            "mpc:{} K={} H={} prior=gp-se({} s)",
            self.cfg.method.method.name(),
            self.cfg.samples,
            self.cfg.horizon,
            self.cfg.prior.lengthscale
        )
    }
    fn begin_episode(&mut self, env: &dyn Env, seed: u64) -> Result<()> {
        let model = EnvDynamics::new(env).map_err(ctl)?;
        let mut p = Planner::new(&self.cfg, &model, seed).map_err(ctl)?;
        p.warm_start(&model).map_err(ctl)?;
        self.planner = Some(p);
        Ok(())
    }
    fn act(&mut self, env: &dyn Env, _obs: &[f64]) -> Result<Vec<f64>> {
        let p = self
            .planner
            .as_mut()
            .ok_or_else(|| ImitationError::Expert("MPC expert used before begin_episode".into()))?;
        let model = EnvDynamics::new(env).map_err(ctl)?;
        Ok(p.step(&model).map_err(ctl)?.0)
    }
}

/// The committed form of a SAC expert: the actor only.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SacActorFile {
    /// Always `"gprl-sac-actor"`.
    pub format: String,
    /// Environment id.
    pub env: String,
    /// The env's action bounds (the actor acts in `[−1, 1]`).
    pub action_low: Vec<f64>,
    /// Upper bounds.
    pub action_high: Vec<f64>,
    /// Where it came from (run, seed, evaluation return).
    pub source: String,
    /// The actor.
    pub actor: Actor,
}

impl SacActorFile {
    /// Write the file (JSON) to `path`, which must not exist; nothing is left on any error.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bad = |why: String| ImitationError::Expert(format!("{}: {why}", path.display()));
        let text = serde_json::to_string(self).map_err(|e| bad(e.to_string()))?;
        super::format::write_new(path, &text).map_err(bad)
    }
}

/// A trained SAC actor acting on its mode.
pub struct SacActorExpert {
    actor: Actor,
    low: Vec<f64>,
    high: Vec<f64>,
    from: String,
}

impl SacActorExpert {
    /// From a SAC run folder (`checkpoint.json` inside), a `checkpoint.json`, or a
    /// [`SacActorFile`]; `space` is the env's action space.
    pub fn load(path: &Path, space: &Space) -> Result<Self> {
        let file = if path.is_dir() {
            path.join("checkpoint.json")
        } else {
            path.to_path_buf()
        };
        let text = std::fs::read_to_string(&file)
            .map_err(|e| ImitationError::Expert(format!("{}: cannot read: {e}", file.display())))?;
        Self::from_text(&text, &path.display().to_string(), space)
    }

    /// From the text of a SAC `checkpoint.json` or a [`SacActorFile`]; `from` names it.
    pub fn from_text(text: &str, from: &str, space: &Space) -> Result<Self> {
        let bad = |why: String| ImitationError::Expert(format!("{from}: {why}"));
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON ({e})")))?;
        let actor_v = if v.get("format").and_then(|f| f.as_str()) == Some("gprl-sac-actor") {
            v.get("actor").cloned()
        } else {
            match v.get("agent") {
                Some(a) if a.get("agent").and_then(|x| x.as_str()) == Some("sac") => {
                    a.get("actor").cloned()
                }
                _ => {
                    return Err(bad(
                        "neither a SAC checkpoint nor a gprl-sac-actor file".into()
                    ))
                }
            }
        };
        let actor: Actor = serde_json::from_value(actor_v.ok_or_else(|| bad("no actor".into()))?)
            .map_err(|e| bad(format!("bad actor ({e})")))?;
        let (low, high) = match space {
            Space::Box { low, high } => (low.clone(), high.clone()),
            _ => return Err(bad("the env's actions are not continuous".into())),
        };
        if actor.act_dim() != low.len() {
            return Err(bad(format!(
                "actor has {} actions, the env {}",
                actor.act_dim(),
                low.len()
            )));
        }
        Ok(Self {
            actor,
            low,
            high,
            from: from.to_string(),
        })
    }

    /// The committed form of this actor.
    ///
    /// Written by `gprl demos actor`; see [`SacActorFile::write`].
    pub fn to_file(&self, env: &str, source: &str) -> SacActorFile {
        SacActorFile {
            format: "gprl-sac-actor".into(),
            env: env.into(),
            action_low: self.low.clone(),
            action_high: self.high.clone(),
            source: source.into(),
            actor: self.actor.clone(),
        }
    }
}

impl Expert for SacActorExpert {
    fn describe(&self) -> String {
        format!("sac:{}", self.from)
    }
    fn begin_episode(&mut self, _env: &dyn Env, _seed: u64) -> Result<()> {
        Ok(())
    }
    fn act(&mut self, _env: &dyn Env, obs: &[f64]) -> Result<Vec<f64>> {
        if obs.len() != self.actor.obs_dim() {
            return Err(ImitationError::Expert(format!(
                "actor takes {} observations, the env gives {}",
                self.actor.obs_dim(),
                obs.len()
            )));
        }
        let o: Vec<f32> = obs.iter().map(|v| *v as f32).collect();
        let a = self
            .actor
            .mode(&o)
            .map_err(|e| ImitationError::Expert(e.to_string()))?;
        Ok(a.iter()
            .enumerate()
            .map(|(j, v)| {
                unscale(*v as f64, self.low[j], self.high[j]).clamp(self.low[j], self.high[j])
            })
            .collect())
    }
}

/// Record `episodes` episodes of `expert` on `env_id`, episode `i` reset with seed `seed + i`.
/// `progress` is called after each episode with its index and return.
pub fn record(
    env_id: &str,
    expert: &mut dyn Expert,
    episodes: usize,
    seed: u64,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<Demonstrations> {
    if episodes == 0 {
        return Err(ImitationError::InvalidConfig {
            field: "episodes",
            value: "0".into(),
            reason: "must be at least 1",
        });
    }
    let env_err = |e: gprl_envs::EnvError| ImitationError::Expert(format!("{env_id}: {e}"));
    let mut env = gprl_envs::make(env_id).map_err(env_err)?;
    let (low, high) = match env.action_space() {
        Space::Box { low, high } => (low, high),
        _ => {
            return Err(ImitationError::Expert(format!(
                "{env_id} has discrete actions; demonstrations need a Box"
            )))
        }
    };
    let obs_dim = env.observation_space().dim();
    let mut d = Demonstrations::new(env_id, obs_dim, low, high, &expert.describe(), seed);
    for i in 0..episodes {
        let s = seed
            .checked_add(i as u64)
            .ok_or_else(|| ImitationError::InvalidConfig {
                field: "seed",
                value: seed.to_string(),
                reason: "seed + episodes overflows u64",
            })?;
        let mut obs = env.reset(Some(s)).map_err(env_err)?.to_vec();
        expert.begin_episode(env.as_ref(), s)?;
        let mut ep = Episode {
            obs: vec![],
            actions: vec![],
            rewards: vec![],
            next_obs: vec![],
            terminated: false,
            truncated: false,
        };
        loop {
            let a = expert.act(env.as_ref(), &obs)?;
            let act = Action::Continuous(Vector::from_slice(&a).map_err(env_err)?);
            let st = env.step(&act).map_err(env_err)?;
            let next = st.obs.to_vec();
            ep.obs.push(obs);
            ep.actions.push(a);
            ep.rewards.push(st.reward);
            ep.next_obs.push(next.clone());
            obs = next;
            if st.terminated || st.truncated {
                ep.terminated = st.terminated;
                ep.truncated = st.truncated && !st.terminated;
                break;
            }
        }
        progress(i, ep.episode_return());
        d.episodes.push(ep);
    }
    Ok(d)
}
