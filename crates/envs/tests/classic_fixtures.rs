//! Replays Gymnasium episodes recorded by `tools/env_fixtures.py` (gymnasium 1.x, numpy 2.x):
//! whole episodes from a given state and action sequence must match to 1e-6 (observations,
//! rewards) with identical terminated / truncated flags, under `make`'s time limits; and
//! `reset(seed)` must give Gymnasium's starting observations (NumPy PCG64 stream).

use gprl_envs::{make, Action, Env, Vector};
use serde_json::Value;

const TOL: f64 = 1e-6;

fn load(stem: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/classic_{stem}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).expect("fixture JSON")
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn action(v: &Value) -> Action {
    match v {
        Value::Number(n) => Action::Discrete(n.as_u64().expect("index") as usize),
        Value::Array(_) => Action::Continuous(Vector::from_slice(&nums(v)).expect("action")),
        _ => panic!("bad action {v}"),
    }
}

fn close(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Replays every episode; returns the largest observation error seen.
fn replay(stem: &str) -> f64 {
    let fx = load(stem);
    let name = fx["env"].as_str().unwrap();
    let mut env = make(name).unwrap();
    assert_eq!(
        env.max_episode_steps(),
        fx["max_episode_steps"].as_u64().map(|x| x as usize)
    );
    let mut worst: f64 = 0.0;
    for (k, ep) in fx["episodes"].as_array().unwrap().iter().enumerate() {
        env.reset(Some(0)).unwrap();
        env.set_state(&nums(&ep["state"])).unwrap();
        let actions = ep["actions"].as_array().unwrap();
        for (t, a) in actions.iter().enumerate() {
            let step = env.step(&action(a)).unwrap();
            let want = nums(&ep["obs"][t]);
            let err = close(&step.obs, &want);
            worst = worst.max(err);
            assert!(
                err <= TOL,
                "{name} episode {k} step {t}: obs {:?} vs {want:?}",
                step.obs
            );
            let r = ep["rewards"][t].as_f64().unwrap();
            assert!(
                (step.reward - r).abs() <= TOL,
                "{name} episode {k} step {t}: reward {} vs {r}",
                step.reward
            );
            assert_eq!(
                step.terminated,
                ep["terminated"][t].as_bool().unwrap(),
                "{name} ep {k} step {t} terminated"
            );
            assert_eq!(
                step.truncated,
                ep["truncated"][t].as_bool().unwrap(),
                "{name} ep {k} step {t} truncated"
            );
        }
        // the episode ended where Gymnasium's did: one more step is refused
        assert!(
            env.step(&action(&actions[0])).is_err(),
            "{name} episode {k}: stepping past the end must fail"
        );
    }
    worst
}

/// `reset(Some(seed))` observations, the steps after them, and a second unseeded reset.
fn resets(stem: &str) {
    let fx = load(stem);
    let name = fx["env"].as_str().unwrap();
    for r in fx["resets"].as_array().unwrap() {
        let seed = r["seed"].as_u64().unwrap();
        let mut env = make(name).unwrap();
        let obs = env.reset(Some(seed)).unwrap();
        assert_eq!(obs.to_vec(), nums(&r["obs"]), "{name} reset(seed={seed})");
        for (t, a) in r["actions"].as_array().unwrap().iter().enumerate() {
            let step = env.step(&action(a)).unwrap();
            let want = nums(&r["step_obs"][t]);
            assert!(
                close(&step.obs, &want) <= TOL,
                "{name} seed {seed} step {t}: {:?} vs {want:?}",
                step.obs
            );
            assert!((step.reward - r["rewards"][t].as_f64().unwrap()).abs() <= TOL);
        }
        let obs2 = env.reset(None).unwrap();
        assert_eq!(
            obs2.to_vec(),
            nums(&r["obs_next_reset"]),
            "{name} second reset after seed {seed}"
        );
    }
}

#[test]
fn cartpole_matches_gymnasium() {
    let worst = replay("cartpole");
    eprintln!("cartpole: largest observation error {worst:e}");
    resets("cartpole");
    assert!(worst <= TOL);
}

#[test]
fn acrobot_matches_gymnasium() {
    let worst = replay("acrobot");
    eprintln!("acrobot: largest observation error {worst:e}");
    resets("acrobot");
    assert!(worst <= TOL);
}

#[test]
fn mountain_car_matches_gymnasium() {
    let worst = replay("mountain_car");
    eprintln!("mountain_car: largest observation error {worst:e}");
    resets("mountain_car");
    assert!(worst <= TOL);
}

#[test]
fn mountain_car_continuous_matches_gymnasium() {
    let worst = replay("mountain_car_continuous");
    eprintln!("mountain_car_continuous: largest observation error {worst:e}");
    resets("mountain_car_continuous");
    assert!(worst <= TOL);
}

#[test]
fn pendulum_matches_gymnasium() {
    let worst = replay("pendulum");
    eprintln!("pendulum: largest observation error {worst:e}");
    resets("pendulum");
    assert!(worst <= TOL);
}
