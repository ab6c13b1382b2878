//! LunarLander-v3 against Gymnasium 1.x (pybox2d 2.3.10, i.e. Box2D 2.3.0). Fixtures written by
//! `tools/.venv/bin/python tools/lunar_fixtures.py` (tests/fixtures/lunar_steps.json,
//! tests/fixtures/lunar_stats.json).
//!
//! On the default engine (Box2D 2.3.0, the source Gymnasium runs) every comparison is exact: the
//! same observations, rewards and episode ends bit for bit. With the `box2d-rs` feature the same
//! comparisons also run on box2d-rs (Box2D 2.4.1 ported to Rust) with its measured tolerances.

use gprl_envs::lunar_lander::{
    heuristic, Engine, LunarLander, LunarLanderConfig, NpRandom, ResetOptions,
};
use gprl_envs::{Action, Env, Vector};
use serde_json::Value;

const STEPS_FIXTURE: &str = include_str!("fixtures/lunar_steps.json");
const STATS_FIXTURE: &str = include_str!("fixtures/lunar_stats.json");

/// How closely an engine must follow Gymnasium step by step.
#[derive(Clone, Copy)]
struct Tol {
    /// Steps compared (the issue asks for 20; Box2D 2.3: every recorded step).
    matched_steps: usize,
    /// Observation tolerance over those steps.
    obs: f64,
    /// Reward tolerance.
    reward: f64,
}

/// Box2D 2.3.0: Gymnasium's engine and source, so nothing may differ.
const EXACT: Tol = Tol {
    matched_steps: usize::MAX,
    obs: 0.0,
    reward: 0.0,
};

/// box2d-rs (Box2D 2.4.1): observations measured ≤ 8.7e-5 over the first 20 steps in all 7
/// runs. The reward is a difference of shaping terms that are 100× observation-level quantities,
/// so the ~3e-5 observation differences (2.4.1 vs 2.3 solving reset's large leg-joint
/// correction) show up ×100: measured ≤ 4.0e-3.
#[cfg(feature = "box2d-rs")]
const BOX2D_RS: Tol = Tol {
    matched_steps: 20,
    obs: 1e-3,
    reward: 5e-3,
};

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Exact draws are stored as Python `repr` strings (serde_json's default float parsing can be
/// 1 ulp off); Rust's `str::parse` is exact.
fn exact(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().parse().unwrap())
        .collect()
}

fn action(v: &Value, continuous: bool) -> Action {
    if continuous {
        Action::Continuous(Vector::from_slice(&f64s(v)).unwrap())
    } else {
        Action::Discrete(v.as_u64().unwrap() as usize)
    }
}

fn make(continuous: bool, wind: bool) -> LunarLander {
    make_on(Engine::default(), continuous, wind)
}

fn make_on(engine: Engine, continuous: bool, wind: bool) -> LunarLander {
    LunarLander::with_engine(
        LunarLanderConfig {
            continuous,
            enable_wind: wind,
            ..Default::default()
        },
        engine,
    )
    .unwrap()
}

fn assert_close(what: &str, ours: &[f64], theirs: &[f64], tol: f64) {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert!(
            (a - b).abs() <= tol,
            "{what}[{i}]: ours {a} vs gymnasium {b} (|diff| {})",
            (a - b).abs()
        );
    }
}

/// Per step: (max |ours − Gymnasium| over the observation, |reward difference|).
fn compare_run(
    env: &mut LunarLander,
    run: &Value,
    reset_obs: &[f64],
    inject: bool,
    tol: Tol,
) -> Vec<(f64, f64)> {
    let cont = run["continuous"].as_bool().unwrap();
    assert_close("reset obs", reset_obs, &f64s(&run["reset_obs"]), tol.obs);
    let disp: Vec<Vec<f64>> = run["dispersion"]
        .as_array()
        .unwrap()
        .iter()
        .map(exact)
        .collect();
    let mut errs = Vec::new();
    let n = run["actions"].as_array().unwrap().len();
    for t in 0..n {
        let a = action(&run["actions"][t], cont);
        let s = if inject {
            env.step_with_dispersion(&a, [disp[t + 1][0], disp[t + 1][1]])
        } else {
            env.step(&a)
        }
        .unwrap();
        let obs = f64s(&run["obs"][t]);
        let r = run["reward"][t].as_f64().unwrap();
        let e = s
            .obs
            .iter()
            .zip(&obs)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        errs.push((e, (s.reward - r).abs()));
        if t < tol.matched_steps {
            let what = format!("seed {} cont {cont} step {t}", run["seed"]);
            assert_close(&format!("{what} obs"), &s.obs, &obs, tol.obs);
            assert!(
                (s.reward - r).abs() <= tol.reward,
                "{what} reward: ours {} vs {r}",
                s.reward
            );
            assert_eq!(
                s.terminated,
                run["terminated"][t].as_bool().unwrap(),
                "{what} terminated"
            );
        }
        if s.terminated {
            break;
        }
    }
    errs
}

#[test]
fn first_steps_match_gymnasium_from_the_same_seed() {
    first_steps_from_the_same_seed(Engine::default(), EXACT);
}

#[cfg(feature = "box2d-rs")]
#[test]
fn first_steps_match_gymnasium_from_the_same_seed_on_box2d_rs() {
    first_steps_from_the_same_seed(Engine::Box2dRs, BOX2D_RS);
}

fn first_steps_from_the_same_seed(engine: Engine, tol: Tol) {
    let fx: Value = serde_json::from_str(STEPS_FIXTURE).unwrap();
    for run in fx["runs"].as_array().unwrap() {
        let (cont, wind) = (
            run["continuous"].as_bool().unwrap(),
            run["enable_wind"].as_bool().unwrap(),
        );
        let mut env = make_on(engine, cont, wind);
        let obs = env.reset(Some(run["seed"].as_u64().unwrap())).unwrap();
        // NpRandom reproduces Gymnasium's generator: the same terrain and force, bit for bit.
        let (h, f) = env.episode_inputs().unwrap();
        assert_eq!(
            h.to_vec(),
            exact(&run["heights"]),
            "heights, seed {}",
            run["seed"]
        );
        assert_eq!(
            f.to_vec(),
            exact(&run["force"]),
            "force, seed {}",
            run["seed"]
        );
        let errs = compare_run(&mut env, run, &obs, false, tol);
        let max = |v: &[(f64, f64)], k: usize| {
            v.iter()
                .map(|e| if k == 0 { e.0 } else { e.1 })
                .fold(0.0, f64::max)
        };
        let first = &errs[..20.min(errs.len())];
        eprintln!(
            "{} seed {} continuous {cont} wind {wind}: first 20 steps max |obs diff| {:.1e}, |reward diff| {:.1e}; \
             all {} steps {:.1e}, {:.1e}",
            engine.name(),
            run["seed"],
            max(first, 0),
            max(first, 1),
            errs.len(),
            max(&errs, 0),
            max(&errs, 1)
        );
    }
}

#[test]
fn first_steps_match_gymnasium_with_injected_draws() {
    first_steps_with_injected_draws(Engine::default(), EXACT);
}

#[cfg(feature = "box2d-rs")]
#[test]
fn first_steps_match_gymnasium_with_injected_draws_on_box2d_rs() {
    first_steps_with_injected_draws(Engine::Box2dRs, BOX2D_RS);
}

fn first_steps_with_injected_draws(engine: Engine, tol: Tol) {
    let fx: Value = serde_json::from_str(STEPS_FIXTURE).unwrap();
    for run in fx["runs"].as_array().unwrap() {
        let (cont, wind) = (
            run["continuous"].as_bool().unwrap(),
            run["enable_wind"].as_bool().unwrap(),
        );
        let mut env = make_on(engine, cont, wind);
        let d0 = exact(&run["dispersion"][0]);
        let idx: Vec<i64> = run["wind_torque_idx"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        let opts = ResetOptions {
            heights: Some(exact(&run["heights"])),
            force: Some(exact(&run["force"]).try_into().unwrap()),
            wind_torque_idx: Some([idx[0], idx[1]]),
            dispersion: Some([d0[0], d0[1]]),
        };
        // A different seed: every random input comes from the fixture.
        let obs = env.reset_with_options(Some(987_654), &opts).unwrap();
        compare_run(&mut env, run, &obs, true, tol);
    }
    // The simple form: heights and force only.
    let run = &fx["runs"][0];
    let mut a = make_on(engine, false, false);
    let mut b = make_on(engine, false, false);
    let f: [f64; 2] = exact(&run["force"]).try_into().unwrap();
    let oa = a
        .reset_with(Some(0), Some(&exact(&run["heights"])), Some(f))
        .unwrap();
    let ob = b.reset(Some(0)).unwrap();
    assert_eq!(oa, ob);
}

/// A controlled landing (fixture "drop"): the bodies' state set 5 cm above the pad, then no-ops
/// until the lander falls asleep. On Box2D 2.3 touchdown, the bounce on the legs, the leg-limit
/// hits and the settling match Gymnasium exactly, and the lander sleeps at the same step (68).
#[test]
fn controlled_landing_matches_gymnasium_until_the_leg_limits() {
    controlled_landing(Engine::default(), usize::MAX, EXACT, 0);
}

/// On box2d-rs the landing matches to 1e-3 for the first 31 steps; then a leg hits its joint
/// limit, where Box2D 2.4.1's sequential joint solve and 2.3's 3×3 block solve differ (emulated
/// only approximately, see `box2d_rs.rs`): that lander comes to rest 4 steps later (72 vs 68).
#[cfg(feature = "box2d-rs")]
#[test]
fn controlled_landing_matches_gymnasium_until_the_leg_limits_on_box2d_rs() {
    // (rewards measured ≤ 2.2e-3)
    controlled_landing(Engine::Box2dRs, 31, BOX2D_RS, 20);
}

/// `matched` steps compared within `tol`; the step the lander falls asleep within `-5 ..= slack`
/// of Gymnasium's (exactly Gymnasium's for `slack` 0).
fn controlled_landing(engine: Engine, matched: usize, tol: Tol, slack: usize) {
    let fx: Value = serde_json::from_str(STEPS_FIXTURE).unwrap();
    let d = &fx["drop"];
    let mut env = make_on(engine, false, false);
    env.reset(Some(d["seed"].as_u64().unwrap())).unwrap();
    env.set_state(&exact(&d["state"])).unwrap();
    let n = d["obs"].as_array().unwrap().len();
    let mut ours_end = None;
    for t in 0..n + 40 {
        let s = env.step(&Action::Discrete(0)).unwrap();
        if t < matched.min(n) {
            assert_close(
                &format!("drop step {t} obs"),
                &s.obs,
                &f64s(&d["obs"][t]),
                tol.obs,
            );
            if t > 0 {
                // (step 0's reward depends on the shaping baseline each side set)
                let r = d["reward"][t].as_f64().unwrap();
                assert!(
                    (s.reward - r).abs() <= tol.reward,
                    "drop step {t} reward {} vs {r}",
                    s.reward
                );
            }
            assert_eq!(s.terminated, d["terminated"][t].as_bool().unwrap());
        }
        if s.terminated {
            assert_eq!(s.reward, 100.0, "the lander falls asleep: landed");
            ours_end = Some(t + 1);
            break;
        }
    }
    let gym_end = d["terminated"]
        .as_array()
        .unwrap()
        .iter()
        .position(|x| x.as_bool().unwrap())
        .map(|t| t + 1);
    eprintln!(
        "{}: controlled landing asleep after {ours_end:?} steps (gymnasium {gym_end:?})",
        engine.name()
    );
    let (o, g) = (ours_end.unwrap(), gym_end.unwrap());
    if slack == 0 {
        assert_eq!(o, g, "settling time");
    } else {
        assert!(
            o + 5 >= g && o <= g + slack,
            "settling time ours {o} vs gymnasium {g}"
        );
    }
}

fn stats(
    engine: Engine,
    cfg: LunarLanderConfig,
    policy: &str,
    episodes: u64,
) -> (Vec<f64>, Vec<f64>) {
    let mut env = LunarLander::with_engine(cfg.clone(), engine).unwrap();
    let (mut rets, mut lens) = (Vec::new(), Vec::new());
    for seed in 0..episodes {
        let mut obs = env.reset(Some(seed)).unwrap();
        let mut arng = NpRandom::new(10_000 + seed);
        let (mut ret, mut n) = (0.0, 0usize);
        // Gymnasium's registry wraps LunarLander-v3 in TimeLimit(1000).
        while n < 1000 {
            let a = match policy {
                "heuristic" => heuristic(&obs, cfg.continuous),
                _ => Action::Discrete((arng.random() * 4.0) as usize),
            };
            let s = env.step(&a).unwrap();
            ret += s.reward;
            n += 1;
            obs = s.obs;
            if s.terminated {
                break;
            }
        }
        rets.push(ret);
        lens.push(n as f64);
    }
    (rets, lens)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Standard error of the mean of the paired differences.
fn paired_se(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let m = mean(&d);
    (d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (d.len() as f64 - 1.0) / d.len() as f64)
        .sqrt()
}

/// Box2D 2.3: every episode (heuristic discrete / continuous / with wind over 100 seeds, the
/// random policy over 1000) has Gymnasium's return and length exactly, so the means agree too.
#[test]
fn episode_statistics_match_gymnasium() {
    episode_statistics(Engine::default(), None);
}

/// box2d-rs: the relative gap of the mean from Gymnasium's (return, length) must stay within the
/// issue's 5%. Episodes are paired by seed (the same terrain, force and dispersion draws), so a
/// gap is the physics engine, not sampling noise (the test prints them; docs/design/lunar-engine.md
/// has the measurements). Wind episodes (sd of the return ≈ 170) are reported, not asserted.
#[cfg(feature = "box2d-rs")]
#[test]
fn episode_statistics_match_gymnasium_on_box2d_rs() {
    episode_statistics(Engine::Box2dRs, Some((0.05, 0.05)));
}

/// `tolerance`: the allowed relative gap of the means; `None`: every episode exactly.
fn episode_statistics(engine: Engine, tolerance: Option<(f64, f64)>) {
    let fx: Value = serde_json::from_str(STATS_FIXTURE).unwrap();
    let mut failures = Vec::new();
    for st in fx["stats"].as_array().unwrap() {
        let policy = st["policy"].as_str().unwrap();
        let cfg = LunarLanderConfig {
            continuous: st["continuous"].as_bool().unwrap(),
            enable_wind: st["enable_wind"].as_bool().unwrap(),
            ..Default::default()
        };
        let n = st["episodes"].as_u64().unwrap();
        let (rets, lens) = stats(engine, cfg.clone(), policy, n);
        let (g_rets, g_lens) = (f64s(&st["returns"]), f64s(&st["lengths"]));
        let (mr, ml) = (mean(&rets), mean(&lens));
        let (gr, gl) = (
            st["mean_return"].as_f64().unwrap(),
            st["mean_length"].as_f64().unwrap(),
        );
        let differ = rets
            .iter()
            .zip(&g_rets)
            .zip(lens.iter().zip(&g_lens))
            .filter(|((r, gr), (l, gl))| r != gr || l != gl)
            .count();
        let line = format!(
            "{} {policy} continuous {} wind {} ({n} episodes): return ours {mr:.2} vs gymnasium {gr:.2} \
             ({:+.1}%, paired se {:.2}), length ours {ml:.2} vs {gl:.2} ({:+.1}%, paired se {:.2}); \
             {differ} episodes differ",
            engine.name(),
            cfg.continuous,
            cfg.enable_wind,
            100.0 * (mr - gr) / gr.abs(),
            paired_se(&rets, &g_rets),
            100.0 * (ml - gl) / gl,
            paired_se(&lens, &g_lens)
        );
        eprintln!("{line}");
        match tolerance {
            None => {
                if differ > 0 {
                    failures.push(line);
                }
            }
            Some(_) if cfg.enable_wind => {}
            Some((tr, tl)) => {
                if (mr - gr).abs() > tr * gr.abs() || (ml - gl).abs() > tl * gl {
                    failures.push(line);
                }
            }
        }
    }
    assert!(failures.is_empty(), "outside tolerance: {failures:#?}");
}

#[test]
fn same_seed_same_episode_bit_for_bit() {
    for cont in [false, true] {
        let run = |seed| {
            let mut env = make(cont, true);
            let mut obs = env.reset(Some(seed)).unwrap();
            let mut out = vec![obs.to_vec()];
            for _ in 0..300 {
                let s = env.step(&heuristic(&obs, cont)).unwrap();
                out.push(s.obs.to_vec());
                out.push(vec![s.reward]);
                obs = s.obs;
                if s.terminated {
                    break;
                }
            }
            out
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
    }
}

#[test]
fn clone_is_an_independent_exact_copy() {
    let mut env = make(false, true);
    let mut obs = env.reset(Some(3)).unwrap();
    for _ in 0..60 {
        let s = env.step(&heuristic(&obs, false)).unwrap();
        assert!(!s.terminated);
        obs = s.obs;
    }
    env.set_state(&env.state()).unwrap();
    let mut copy = env.boxed_clone();
    assert_eq!(copy.state(), env.state());
    assert_eq!(copy.observe(), env.observe());
    // Both continue identically (RNG included) …
    for _ in 0..150 {
        let a = heuristic(&env.observe(), false);
        let (s1, s2) = (env.step(&a), copy.step(&a));
        assert_eq!(s1, s2);
        if s1.map(|s| s.terminated).unwrap_or(true) {
            break;
        }
    }
    // … and stepping the copy leaves the original alone.
    let mut env2 = make(false, false);
    env2.reset(Some(4)).unwrap();
    let before = env2.state();
    let mut c2 = env2.boxed_clone();
    for _ in 0..10 {
        c2.step(&Action::Discrete(2)).unwrap();
    }
    assert_eq!(env2.state(), before);
    assert_ne!(c2.state(), before);
}

/// A snapshot taken at any step — in flight, touching down, bouncing on the legs, resting, after a
/// `set_state`, of a snapshot — evolves bit for bit like the original: on Box2D 2.3 the world is
/// copied with its solver state (contacts' warm-start impulses, joint impulses and limit states,
/// the broad-phase tree, sleep timers). Heuristic episodes land and fall asleep, random ones crash.
#[test]
fn snapshots_evolve_exactly_like_the_original() {
    for (cont, wind, seed, policy) in [
        (false, false, 0, "heuristic"),
        (true, false, 3, "heuristic"),
        (false, true, 5, "heuristic"),
        (true, true, 6, "heuristic"),
        (false, false, 1, "random"),
        (true, false, 2, "random"),
    ] {
        let mut env = make(cont, wind);
        let mut obs = env.reset(Some(seed)).unwrap();
        let mut arng = NpRandom::new(seed);
        let (mut actions, mut steps, mut snaps) = (Vec::new(), Vec::new(), Vec::new());
        let mut teleport = Vec::new();
        for t in 0..1000 {
            if t == 40 {
                // a teleport mid-flight (the earlier snapshots get it too when they reach it)
                teleport = env.state();
                teleport[1] -= 0.5;
                env.set_state(&teleport).unwrap();
            }
            if t % 3 == 0 {
                let snap = env.clone();
                // a snapshot of a snapshot
                let snap = if t % 2 == 0 { snap.clone() } else { snap };
                snaps.push((t, snap));
            }
            let a = match policy {
                "heuristic" => heuristic(&obs, cont),
                _ if cont => Action::Continuous(Vector::from([
                    2.0 * arng.random() - 1.0,
                    2.0 * arng.random() - 1.0,
                ])),
                _ => Action::Discrete((arng.random() * 4.0) as usize),
            };
            let s = env.step(&a).unwrap();
            obs = s.obs;
            actions.push(a);
            steps.push(s);
            if s.terminated {
                break;
            }
        }
        let n = actions.len();
        assert!(n > 40, "seed {seed}: {n} steps");
        for (t0, mut snap) in snaps {
            for t in t0..n {
                if t == 40 && t0 < 40 {
                    snap.set_state(&teleport).unwrap();
                }
                let s = snap.step(&actions[t]).unwrap();
                assert_eq!(
                    s, steps[t],
                    "seed {seed} {policy}: snapshot of step {t0}, step {t}"
                );
            }
            assert_eq!(snap.state(), env.state());
        }
    }
}

/// Worlds stepped on two threads at once (and an env built on one thread, stepped on another)
/// give exactly the single-threaded episodes: Box2D shares no mutable state between worlds.
#[test]
fn worlds_on_two_threads_match_one_thread() {
    let episode = |mut env: LunarLander, seed: u64| -> Vec<Vector> {
        let mut obs = env.reset(Some(seed)).unwrap();
        let mut out = vec![obs];
        for _ in 0..400 {
            let s = env.step(&heuristic(&obs, true)).unwrap();
            obs = s.obs;
            out.push(obs);
            if s.terminated {
                break;
            }
        }
        out
    };
    let one: Vec<_> = (0..6).map(|s| episode(make(true, true), s)).collect();
    let two: Vec<_> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..6)
            .map(|s| {
                let env = make(true, true);
                sc.spawn(move || episode(env, s))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(one, two);
}

#[test]
fn errors_and_spaces() {
    let mut env = make(false, false);
    assert!(env.step(&Action::Discrete(0)).is_err(), "step before reset");
    env.reset(Some(0)).unwrap();
    assert!(env.step(&Action::Discrete(4)).is_err());
    assert!(env
        .step(&Action::Continuous(Vector::from([0.0, 0.0])))
        .is_err());
    assert!(env.set_state(&[0.0; 5]).is_err());
    assert!(env.reset_with(None, Some(&[1.0; 3]), None).is_err());
    assert!(env.reset_with(None, Some(&[1e9; 12]), None).is_err());
    assert!(env.reset_with(None, None, Some([f64::NAN, 0.0])).is_err());
    env.reset(Some(0)).unwrap();
    assert!(env.set_state(&[1e9; 18]).is_err());
    assert!(env
        .step_with_dispersion(&Action::Discrete(2), [5.0, 0.0])
        .is_err());
    let mut c = make(true, false);
    c.reset(None).unwrap();
    assert!(c
        .step(&Action::Continuous(Vector::from([1.5, 0.0])))
        .is_err());
    assert!(c
        .step(&Action::Continuous(Vector::from([1.0, -1.0])))
        .is_ok());
    assert_eq!(env.observation_space().dim(), 8);
    assert_eq!(c.action_space().dim(), 2);
    assert_eq!(env.dt(), 0.02);
    // An episode ends and then needs a reset.
    let mut obs = env.reset(Some(1)).unwrap();
    loop {
        let s = env.step(&heuristic(&obs, false)).unwrap();
        obs = s.obs;
        if s.terminated {
            break;
        }
    }
    assert!(env.step(&Action::Discrete(0)).is_err());
}

#[test]
fn render_draws_terrain_lander_and_flags() {
    let mut env = make(false, false);
    env.reset(Some(0)).unwrap();
    let f = env.render();
    assert_eq!((f.width, f.height, f.rgb.len()), (600, 400, 600 * 400 * 3));
    let px = |x: usize, y_up: usize| {
        let i = ((399 - y_up) * 600 + x) * 3;
        (f.rgb[i], f.rgb[i + 1], f.rgb[i + 2])
    };
    assert_eq!(px(100, 395), (0, 0, 0), "sky is black");
    assert_eq!(px(300, 20), (255, 255, 255), "ground is white");
    // The lander's centre (body origin ≈ 1 px above y = 400 - few px after one step): purple.
    let (lx, ly) = {
        let s = env.state();
        ((s[0] * 30.0) as usize, (s[1] * 30.0) as usize - 5)
    };
    assert_eq!(px(lx, ly), (128, 102, 230), "lander fill");
    // Flag cloth (yellow) just right of the left pole, near its top.
    let fy = (400.0 / 30.0 / 4.0 * 30.0 + 45.0) as usize;
    assert_eq!(px(8 * 30 + 5, fy), (204, 204, 0), "flag");
}
