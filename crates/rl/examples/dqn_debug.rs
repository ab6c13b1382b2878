//! Diagnostics for DQN on the chain: learned Q vs the true optimal Q.
use gprl_envs::Env;
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::chain::ChainEnv;
use gprl_rl::dqn::{Dqn, DqnConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut env = ChainEnv::new(6, 0.2, 50);
    let cfg = DqnConfig {
        learning_rate: 1e-3,
        learning_starts: 200,
        batch_size: 32,
        train_freq: 4,
        gradient_steps: 1,
        target_update_interval: 100,
        total_timesteps: 5000,
        exploration_fraction: 0.5,
        net_arch: vec![64, 64],
        gamma: 0.9,
        ..Default::default()
    };
    let mut agent = Dqn::new(cfg, 1, &env.action_space(), 0)?;
    let mut obs = env.reset(Some(0))?;
    for t in 0..5000 {
        let a = agent.act(&obs, Mode::Explore)?;
        let st = env.step(&a)?;
        agent.observe(&Transition {
            obs,
            action: a,
            reward: st.reward,
            next_obs: st.obs,
            terminated: st.terminated,
            truncated: st.truncated,
        })?;
        let m = agent.update()?;
        obs = if st.terminated || st.truncated {
            env.reset(None)?
        } else {
            st.obs
        };
        if t % 1000 == 999 {
            println!("t {t} loss {:?}", m.get("loss"));
            for s in 0..6 {
                let q = agent
                    .q_values(&gprl_envs::Obs::from([s as f64 / 5.0]))?
                    .unwrap();
                println!(
                    "  s {s}: {:?}",
                    q.iter()
                        .map(|x| (x.0 * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>()
                );
            }
        }
    }
    // true Q*: right from s reaches 5 in (5-s) steps: gamma^(4-s); trap 0.2 at s=0 left.
    Ok(())
}
