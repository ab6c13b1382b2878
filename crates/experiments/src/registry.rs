//! The agent registry: every agent a run file can name in its `[agent]` table (`type = "..."`),
//! with how to build it for an environment, validate its hyperparameters and label it in the
//! tables.
//!
//! The registry sits above the agent crates (`gprl-rl`: random, DQN, GP-Q, SAC; `gprl-imitation`:
//! the continuous imitation agents, CSIL, BC and IQ-Learn), so that `gprl train` / `gprl eval` can build — and, through
//! [`gprl_rl::agent::Agent::load`], reload from a run folder — any agent, while the agent crates
//! stay plain libraries that know nothing of each other. Adding an agent is one variant here
//! plus its arms in [`AgentConfig::validate`], [`AgentConfig::label`] and [`build_agent`].

use crate::error::Result;
use gprl_envs::Env;
use gprl_imitation::continuous::{ImitationAgent, ImitationConfig, Method as ImitationMethod};
use gprl_rl::agent::Agent;
use gprl_rl::dqn::{Dqn, DqnConfig};
use gprl_rl::gpq::{GpqAgent, GpqConfig};
use gprl_rl::random::RandomAgent;
use gprl_rl::sac::{Sac, SacConfig};
use gprl_rl::seeding::derive_seed;

/// Which agent a run trains, with its hyperparameters (`[agent]` table, `type = "..."`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum AgentConfig {
    /// Uniform random policy (no fields; a struct variant so that serde refuses any field
    /// given with it, which an internally tagged unit variant would silently ignore).
    Random {},
    /// DQN (SB3 semantics).
    Dqn(DqnConfig),
    /// GP-Q / GP-SARSA (Algorithm 3.1).
    Gpq(GpqConfig),
    /// Soft actor-critic (SB3 semantics; continuous actions).
    Sac(SacConfig),
    /// Continuous imitation from demonstrations (CSIL, BC, IQ-Learn; `gprl imitate --method`).
    Imitation(ImitationConfig),
}

impl AgentConfig {
    /// Whether the agent saves a whole training state
    /// ([`gprl_rl::agent::Agent::save_training`]), so that its runs can be resumed.
    pub fn resumable(&self) -> bool {
        matches!(self, AgentConfig::Sac(_) | AgentConfig::Imitation(_))
    }

    /// Validate the agent's hyperparameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            AgentConfig::Random {} => Ok(()),
            AgentConfig::Dqn(c) => Ok(c.validate()?),
            AgentConfig::Gpq(c) => Ok(c.validate()?),
            AgentConfig::Sac(c) => Ok(c.validate()?),
            AgentConfig::Imitation(c) => Ok(c.validate()?),
        }
    }

    /// Short agent label as in the thesis tables (`"GP-Q (SVGP)"`, `"DQN (MLP)"`, ...).
    pub fn label(&self) -> String {
        match self {
            AgentConfig::Random {} => "RANDOM".into(),
            AgentConfig::Dqn(d) if d.net_arch.is_empty() => "DQN (Linear)".into(),
            AgentConfig::Dqn(_) => "DQN (MLP)".into(),
            AgentConfig::Gpq(g) => g.label(),
            AgentConfig::Sac(c) if c.use_sde => "SAC (gSDE)".into(),
            AgentConfig::Sac(_) => "SAC".into(),
            AgentConfig::Imitation(c) => match c.method {
                ImitationMethod::Csil => "CSIL".into(),
                ImitationMethod::Bc => "BC".into(),
                ImitationMethod::Iqlearn => "IQ-Learn".into(),
            },
        }
    }
}

/// Build the agent `cfg` names for `env` (its observation and action spaces), seeded from the
/// run seed's `"agent"` stream.
pub fn build_agent(cfg: &AgentConfig, run_seed: u64, env: &mut dyn Env) -> Result<Box<dyn Agent>> {
    let obs_dim = env.observation_space().dim();
    let aspace = env.action_space();
    let seed = derive_seed(run_seed, "agent");
    Ok(match cfg {
        AgentConfig::Random {} => Box::new(RandomAgent::new(&aspace, seed)?),
        AgentConfig::Dqn(d) => Box::new(Dqn::new(d.clone(), obs_dim, &aspace, seed)?),
        AgentConfig::Gpq(g) => Box::new(GpqAgent::new(g.clone(), obs_dim, &aspace, seed)?),
        AgentConfig::Sac(c) => Box::new(Sac::new(c.clone(), obs_dim, &aspace, seed)?),
        AgentConfig::Imitation(c) => {
            Box::new(ImitationAgent::new(c.clone(), obs_dim, &aspace, seed)?)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_takes_no_fields() {
        let ok: AgentConfig = toml::from_str("type = \"random\"").unwrap();
        assert_eq!(ok, AgentConfig::Random {});
        let err = toml::from_str::<AgentConfig>("type = \"random\"\nlr = 0.1").unwrap_err();
        assert!(err.to_string().contains("lr"), "{err}");
    }

    #[test]
    fn sac_builds_for_continuous_envs_round_trips_its_state_and_refuses_discrete_ones() {
        for (env, sde) in [
            ("Pendulum-v1", false),
            ("MountainCarContinuous-v0", true),
            ("LunarLanderContinuous-v3", false),
        ] {
            let cfg = AgentConfig::Sac(SacConfig {
                use_sde: sde,
                net_arch: vec![16, 16],
                ..SacConfig::default()
            });
            let mut env = gprl_envs::make(env).unwrap();
            let agent = build_agent(&cfg, 3, env.as_mut()).unwrap();
            let state = agent.save().unwrap();
            let mut fresh = build_agent(&cfg, 4, env.as_mut()).unwrap();
            assert_ne!(fresh.save().unwrap(), state);
            fresh.load(&state).unwrap();
            assert_eq!(fresh.save().unwrap(), state, "{}", cfg.label());
        }
        let mut cartpole = gprl_envs::make("CartPole-v1").unwrap();
        let sac = AgentConfig::Sac(SacConfig::default());
        assert!(build_agent(&sac, 0, cartpole.as_mut()).is_err());
    }

    #[test]
    fn every_agent_builds_for_cartpole_and_round_trips_its_state() {
        let cfgs = [
            AgentConfig::Random {},
            AgentConfig::Dqn(DqnConfig::default()),
            AgentConfig::Gpq(GpqConfig::default()),
        ];
        for cfg in cfgs {
            let mut env = gprl_envs::make("CartPole-v1").unwrap();
            let agent = build_agent(&cfg, 3, env.as_mut()).unwrap();
            let state = agent.save().unwrap();
            let mut fresh = build_agent(&cfg, 4, env.as_mut()).unwrap();
            fresh.load(&state).unwrap();
            assert_eq!(fresh.save().unwrap(), state, "{}", cfg.label());
        }
    }
}
