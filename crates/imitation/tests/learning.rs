//! Short seeded learning tests on Pendulum-v1 with 5 MPC demonstrations: BC beats the uniform
//! random policy by a wide margin; a short CSIL and IQ-Learn run is finite and bit-reproducible
//! (same seed, same checkpoint). CSIL does not improve on BC on these demonstrations (see
//! `docs/design/csil-continuous.md`, "Results"), so no improvement is asserted. The test profile
//! is optimised (`opt-level = 2`).

use gprl_envs::{Action, Space, Vector};
use gprl_imitation::continuous::{ImitationAgent, ImitationConfig, Method};
use gprl_imitation::demos::{record, MpcExpert};
use gprl_rl::agent::{Agent, Mode, Transition};
use rand::{Rng, SeedableRng};

fn evaluate(agent: &mut dyn Agent, episodes: u64) -> f64 {
    let mut env = gprl_envs::make("Pendulum-v1").unwrap();
    let mut total = 0.0;
    for s in 0..episodes {
        let mut obs = env.reset(Some(1000 + s)).unwrap();
        loop {
            let a = agent.act(&obs, Mode::Evaluate).unwrap();
            let st = env.step(&a).unwrap();
            total += st.reward;
            obs = st.obs;
            if st.terminated || st.truncated {
                break;
            }
        }
    }
    total / episodes as f64
}

fn random_return(episodes: u64) -> f64 {
    let mut env = gprl_envs::make("Pendulum-v1").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut total = 0.0;
    for s in 0..episodes {
        env.reset(Some(1000 + s)).unwrap();
        loop {
            let a = Action::Continuous(Vector::from_slice(&[rng.random_range(-2.0..2.0)]).unwrap());
            let st = env.step(&a).unwrap();
            total += st.reward;
            if st.terminated || st.truncated {
                break;
            }
        }
    }
    total / episodes as f64
}

fn train(agent: &mut ImitationAgent, steps: usize) {
    let mut env = gprl_envs::make("Pendulum-v1").unwrap();
    let mut obs = env.reset(Some(7)).unwrap();
    for _ in 0..steps {
        let action = agent.act(&obs, Mode::Explore).unwrap();
        let st = env.step(&action).unwrap();
        agent
            .observe(&Transition {
                obs,
                action,
                reward: st.reward,
                next_obs: st.obs,
                terminated: st.terminated,
                truncated: st.truncated,
            })
            .unwrap();
        agent.update().unwrap();
        obs = if st.terminated || st.truncated {
            env.reset(None).unwrap()
        } else {
            st.obs
        };
    }
}

#[test]
fn bc_beats_random_and_online_runs_are_reproducible_on_pendulum() {
    let demos = record(
        "Pendulum-v1",
        &mut MpcExpert::pendulum(),
        5,
        0,
        &mut |_, _| {},
    )
    .unwrap();
    let expert = demos.mean_return();
    assert!(expert > -250.0, "MPC expert {expert}");
    let path =
        std::env::temp_dir().join(format!("gprl-learning-demos-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&path);
    demos.write(&path).unwrap();
    let space = Space::Box {
        low: vec![-2.0],
        high: vec![2.0],
    };
    let mut cfg = ImitationConfig::new(Method::Bc, path.to_str().unwrap());
    cfg.bc.steps = 3000;
    let mut bc = ImitationAgent::new(cfg.clone(), 3, &space, 0).unwrap();
    bc.pretrain().unwrap();
    let bc_ret = evaluate(&mut bc, 5);
    let rnd = random_return(5);
    assert!(
        bc_ret > rnd + 300.0,
        "BC {bc_ret} vs random {rnd} (expert {expert})"
    );
    for method in [Method::Csil, Method::Iqlearn] {
        let mut c = cfg.clone();
        c.method = method;
        c.bc.steps = 500;
        c.critic_pretrain_steps = 200;
        c.learning_starts = 400;
        c.batch_size = 64;
        let mut a = ImitationAgent::new(c.clone(), 3, &space, 5).unwrap();
        train(&mut a, 600);
        assert_eq!(a.n_updates(), 201, "{method:?}");
        let mut b = ImitationAgent::new(c, 3, &space, 5).unwrap();
        train(&mut b, 600);
        assert_eq!(
            a.save().unwrap(),
            b.save().unwrap(),
            "{method:?} is not reproducible"
        );
        assert!(evaluate(&mut a, 1).is_finite());
    }
    let _ = std::fs::remove_file(&path);
}
