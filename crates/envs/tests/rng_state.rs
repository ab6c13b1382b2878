//! `Env::rng_state` / `set_rng_state`: a fresh env given the state an env had between episodes
//! continues its `reset(None)` stream exactly (what resumable training runs rely on).

use gprl_envs::{make, Action, Env};

fn episode(env: &mut dyn Env, seed: Option<u64>, steps: usize) -> Vec<f64> {
    let mut out = env.reset(seed).unwrap().to_vec();
    let a = match env.action_space() {
        gprl_envs::Space::Discrete { .. } => Action::Discrete(0),
        gprl_envs::Space::Box { low, .. } => {
            Action::Continuous(gprl_envs::Vector::zeros(low.len()))
        }
    };
    for _ in 0..steps {
        let st = env.step(&a).unwrap();
        out.extend_from_slice(&st.obs);
        if st.terminated || st.truncated {
            break;
        }
    }
    out
}

#[test]
fn a_restored_rng_state_continues_the_reset_stream_bit_for_bit() {
    for id in [
        "CartPole-v1",
        "Acrobot-v1",
        "MountainCar-v0",
        "MountainCarContinuous-v0",
        "Pendulum-v1",
        "LunarLander-v3",
        "LunarLanderContinuous-v3",
    ] {
        let mut a = make(id).unwrap();
        assert!(
            a.rng_state().is_none() || id.starts_with("LunarLander"),
            "{id}"
        );
        episode(a.as_mut(), Some(7), 20);
        episode(a.as_mut(), None, 20);
        let saved = a
            .rng_state()
            .unwrap_or_else(|| panic!("{id}: no state after reset"));
        let json = serde_json::to_string(&saved).unwrap();
        let mut b = make(id).unwrap();
        b.set_rng_state(&serde_json::from_str(&json).unwrap())
            .unwrap();
        for _ in 0..3 {
            assert_eq!(
                episode(a.as_mut(), None, 20),
                episode(b.as_mut(), None, 20),
                "{id}"
            );
        }
        // A different state gives a different stream (the check can fail).
        let mut c = make(id).unwrap();
        c.reset(Some(8)).unwrap();
        assert_ne!(c.rng_state(), Some(saved.clone()), "{id}");
    }
}

#[test]
fn an_even_increment_is_refused() {
    let mut env = make("CartPole-v1").unwrap();
    env.reset(Some(0)).unwrap();
    let mut s = env.rng_state().unwrap();
    s.inc[1] &= !1;
    let err = env.set_rng_state(&s).unwrap_err().to_string();
    assert!(err.contains("odd"), "{err}");
}
