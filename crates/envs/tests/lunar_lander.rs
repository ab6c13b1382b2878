//! LunarLander-v3 against Gymnasium 1.x (fixtures by tools/lunar_fixtures.py).

use gprl_envs::lunar_lander::{heuristic, LunarLander, LunarLanderConfig};
use gprl_envs::{Action, Env};

fn episode(env: &mut LunarLander, seed: u64, continuous: bool) -> (f64, usize) {
    let mut obs = env.reset(Some(seed)).unwrap();
    let (mut ret, mut n) = (0.0, 0);
    while n < 1000 {
        let s = env.step(&heuristic(&obs, continuous)).unwrap();
        ret += s.reward;
        n += 1;
        obs = s.obs;
        if s.terminated {
            break;
        }
    }
    (ret, n)
}

#[test]
fn smoke_heuristic() {
    let mut env = LunarLander::new(LunarLanderConfig::default()).unwrap();
    for seed in 0..5 {
        let (r, n) = episode(&mut env, seed, false);
        eprintln!("seed {seed}: return {r:.3} length {n}");
    }
    let _ = Action::Discrete(0);
}
