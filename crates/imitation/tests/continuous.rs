//! Continuous imitation: finite-difference checks of the hetstattri policy's likelihood (with
//! respect to every parameter and the action), the faithful BC loss's stop-gradient structure,
//! the critic's action-gradient penalty (second order), the coherent reward's refinement loss;
//! the demonstration format's round trip and every bad input.

#![allow(clippy::needless_range_loop)]

use gprl_imitation::continuous::bc::faithful_loss;
use gprl_imitation::continuous::critic::{action_gradient_penalty, new_critic, PenaltyWork};
use gprl_imitation::continuous::csil::reward::{refine_loss, MAX_REWARD};
use gprl_imitation::continuous::policy::{PolicyConfig, PolicyPass, StationaryPolicy};
use gprl_imitation::demos::{Demonstrations, Episode};
use gprl_imitation::ImitationError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: f64 = 1e-6;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / 1f64.max(a.abs()).max(b.abs())
}

fn policy(rng: &mut ChaCha8Rng) -> StationaryPolicy<f64> {
    let cfg = PolicyConfig {
        hidden: vec![5],
        bottleneck: 3,
        features: 6,
    };
    let mut p = StationaryPolicy::<f64>::new(2, 2, &cfg, rng).unwrap();
    let n = p.head.num_params();
    let l0 = n - 2 * 36;
    for (i, v) in p.head.params.iter_mut().enumerate() {
        if i >= l0 && (i - l0) % 6 > (i - l0) % 36 / 6 {
            continue; // keep L lower triangular
        }
        *v += rng.random_range(-0.4..0.4);
    }
    for i in 9..12 {
        p.head.params[i] = rng.random_range(-0.5..0.0); // log-lengthscales
    }
    p
}

fn flat(p: &StationaryPolicy<f64>) -> Vec<f64> {
    p.trunk
        .params
        .iter()
        .chain(&p.head.params)
        .copied()
        .collect()
}

fn set(p: &mut StationaryPolicy<f64>, v: &[f64]) {
    let nt = p.trunk.params.len();
    p.trunk.params.copy_from_slice(&v[..nt]);
    p.head.params.copy_from_slice(&v[nt..]);
}

#[test]
fn the_tanh_gaussian_log_density_of_the_policy_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let p = policy(&mut rng);
    let b = 3;
    let obs: Vec<f64> = (0..b * 2).map(|_| rng.random_range(-1.5..1.5)).collect();
    let act: Vec<f64> = (0..b * 2).map(|_| rng.random_range(-0.9..0.9)).collect();
    let w: Vec<f64> = (0..b).map(|_| rng.random_range(-1.0..1.0)).collect();
    let f = |p: &StationaryPolicy<f64>, a: &[f64]| {
        let mut pass = PolicyPass::default();
        p.log_prob(&obs, a, b, &mut pass).unwrap();
        pass.log_prob
            .iter()
            .zip(&w)
            .map(|(l, w)| l * w)
            .sum::<f64>()
    };
    let mut pass = PolicyPass::default();
    p.log_prob(&obs, &act, b, &mut pass).unwrap();
    let da = pass.dlp_daction.clone();
    let mut g = p.zero_grads();
    p.log_prob_backward(&mut pass, &w, &mut g).unwrap();
    let gf: Vec<f64> = g.trunk.iter().chain(&g.head).copied().collect();
    let base = flat(&p);
    let l0 = p.trunk.params.len() + p.head.num_params() - 2 * 36; // L in the flat vector
    let mut q = p.clone();
    let mut checked = 0;
    for i in 0..base.len() {
        if i >= l0 && (i - l0) % 6 > (i - l0) % 36 / 6 {
            // the strict upper triangle of L: no gradient (and a head with it set is refused)
            assert_eq!(gf[i], 0.0);
            continue;
        }
        let (mut vp, mut vm) = (base.clone(), base.clone());
        vp[i] += H;
        vm[i] -= H;
        set(&mut q, &vp);
        let fp = f(&q, &act);
        set(&mut q, &vm);
        let fm = f(&q, &act);
        let fd = (fp - fm) / (2.0 * H);
        if fd == 0.0 && gf[i] == 0.0 {
            continue;
        }
        assert!(rel(fd, gf[i]) < 1e-5, "param {i}: fd {fd} vs {}", gf[i]);
        checked += 1;
    }
    assert!(checked > 50, "{checked}");
    for i in 0..act.len() {
        let (mut ap, mut am) = (act.clone(), act.clone());
        ap[i] += H;
        am[i] -= H;
        // d/da of Σ w_b log π(a_b): the row's own weight times the per-element derivative.
        let fd = (f(&p, &ap) - f(&p, &am)) / (2.0 * H);
        assert!(
            rel(fd, w[i / 2] * da[i]) < 1e-5,
            "action {i}: fd {fd} vs {}",
            w[i / 2] * da[i]
        );
    }
    // A draw's likelihood equals the likelihood of its own actions.
    let noise: Vec<f64> = (0..b * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut s = PolicyPass::default();
    p.sample(&obs, b, &noise, &mut s).unwrap();
    let acts = s.sample.actions.clone();
    p.log_prob(&obs, &acts, b, &mut pass).unwrap();
    for (x, y) in s.sample.log_prob.iter().zip(&pass.log_prob) {
        assert!((x - y).abs() < 1e-6, "{x} vs {y}");
    }
}

#[test]
fn the_faithful_loss_trains_the_mean_with_mse_and_the_std_with_the_nll() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let p = policy(&mut rng);
    let b = 4;
    let obs: Vec<f64> = (0..b * 2).map(|_| rng.random_range(-1.5..1.5)).collect();
    let act: Vec<f64> = (0..b * 2).map(|_| rng.random_range(-0.9..0.9)).collect();
    let mut pass = PolicyPass::default();
    let mut g = p.zero_grads();
    faithful_loss(&p, &obs, &act, b, &mut pass, &mut g).unwrap();
    let gf: Vec<f64> = g.trunk.iter().chain(&g.head).copied().collect();
    let loss = |q: &StationaryPolicy<f64>| {
        let mut pass = PolicyPass::default();
        let mut g = q.zero_grads();
        faithful_loss(q, &obs, &act, b, &mut pass, &mut g).unwrap()
    };
    let base = flat(&p);
    let nt = p.trunk.params.len();
    let l0 = nt + p.head.num_params() - 2 * 36; // L's offset in the flat vector
    let mut q = p.clone();
    for i in 0..base.len() {
        if i >= l0 && (i - l0) % 6 > (i - l0) % 36 / 6 {
            assert_eq!(gf[i], 0.0);
            continue;
        }
        let (mut vp, mut vm) = (base.clone(), base.clone());
        vp[i] += H;
        vm[i] -= H;
        set(&mut q, &vp);
        let (mp, np) = loss(&q);
        set(&mut q, &vm);
        let (mm, nm) = loss(&q);
        // Outside L: the gradient of the MSE alone; in L: of the NLL (the MSE does not depend on L).
        let fd = if i < l0 {
            (mp - mm) / (2.0 * H)
        } else {
            (np - nm) / (2.0 * H)
        };
        assert!(
            rel(fd, gf[i]) < 1e-5,
            "param {i} (L from {l0}): fd {fd} vs {}",
            gf[i]
        );
    }
}

#[test]
fn the_action_gradient_penalty_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut net = new_critic(3, 2, &[16, 16], &mut rng).unwrap();
    let b = 8;
    let obs: Vec<f32> = (0..b * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let act: Vec<f32> = (0..b * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut w = PenaltyWork::default();
    let mut g = vec![0.0f32; net.num_params()];
    let p0 = action_gradient_penalty(&net, &obs, &act, 3, 2, 1.0, &mut w, &mut g).unwrap();
    assert!(p0 > 0.0);
    // The penalty by finite differences of the critic itself (its action gradient) — checks the
    // first-order part — and its parameter gradient along the gradient's direction (f32).
    let q = |net: &gprl_nn::Mlp, a: &[f32]| {
        let mut x = Vec::new();
        gprl_imitation::continuous::critic::critic_input(&obs, a, 3, 2, &mut x);
        net.forward(&x, b, &mut gprl_nn::Cache::default())
            .unwrap()
            .to_vec()
    };
    let mut sq = 0.0f64;
    for r in 0..b {
        for j in 0..2 {
            let (mut ap, mut am) = (act.clone(), act.clone());
            ap[r * 2 + j] += 1e-2;
            am[r * 2 + j] -= 1e-2;
            let d = (q(&net, &ap)[r] as f64 - q(&net, &am)[r] as f64) / 2e-2;
            sq += d * d;
        }
    }
    let fd_p = (sq / b as f64).sqrt();
    assert!((fd_p - p0 as f64).abs() / fd_p < 1e-2, "{fd_p} vs {p0}");
    let n: f64 = g.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
    let base = net.params.clone();
    let h = 1e-2f32;
    let mut at = |s: f32| {
        for ((p, b0), gi) in net.params.iter_mut().zip(&base).zip(&g) {
            *p = b0 + s * gi / n as f32;
        }
        let mut scratch = vec![0.0f32; g.len()];
        action_gradient_penalty(&net, &obs, &act, 3, 2, 1.0, &mut w, &mut scratch).unwrap() as f64
    };
    let fd = (at(h) - at(-h)) / (2.0 * h as f64);
    assert!((fd - n).abs() / n < 2e-2, "directional fd {fd} vs |g| {n}");
}

#[test]
fn the_reward_refinement_loss_matches_finite_differences() {
    for negative in [false, true] {
        let r = vec![1.0f32, -0.5, 2.0, -12.0, 0.3, -7.5];
        let r: Vec<f32> = if negative {
            r.iter().map(|x| x - MAX_REWARD as f32).collect()
        } else {
            r
        };
        let mut dr = Vec::new();
        refine_loss(&r, 2, negative, 1.0, &mut dr);
        for i in 0..r.len() {
            let (mut rp, mut rm) = (r.clone(), r.clone());
            rp[i] += 1e-2;
            rm[i] -= 1e-2;
            let mut s = Vec::new();
            let fd = (refine_loss(&rp, 2, negative, 1.0, &mut s).0 as f64
                - refine_loss(&rm, 2, negative, 1.0, &mut s).0 as f64)
                / 2e-2;
            assert!(
                (fd - dr[i] as f64).abs() < 1e-3,
                "{negative} {i}: {fd} vs {}",
                dr[i]
            );
        }
    }
}

fn demo_set() -> Demonstrations {
    let mut d = Demonstrations::new("Pendulum-v1", 3, vec![-2.0], vec![2.0], "test", 0);
    d.episodes.push(Episode {
        obs: vec![vec![1.0, 0.0, 0.1], vec![0.9, 0.1, 0.2]],
        actions: vec![vec![2.0], vec![-1.0]],
        rewards: vec![-1.0, -0.5],
        next_obs: vec![vec![0.9, 0.1, 0.2], vec![0.8, 0.2, 0.3]],
        terminated: false,
        truncated: true,
    });
    d
}

#[test]
fn demonstrations_round_trip_and_derive_sarsa_tuples() {
    let d = demo_set();
    let dir = std::env::temp_dir().join(format!("gprl-demos-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let p = dir.join("d.json");
    d.write(&p).unwrap();
    assert_eq!(Demonstrations::read(&p).unwrap(), d);
    // Never overwrites.
    let e = d.write(&p).unwrap_err();
    assert!(e.to_string().contains("refusing to overwrite"), "{e}");
    let t = d.transitions();
    assert_eq!(t.actions, vec![0.999f32, -0.5]);
    assert_eq!(t.next_actions, vec![-0.5, -0.5]);
    assert_eq!(t.dones, vec![0.0, 0.0]);
    let _ = std::fs::remove_dir_all(&dir);
}

fn refused(text: &str) -> String {
    match Demonstrations::from_json(text, "x.json") {
        Err(ImitationError::Demos { why, .. }) => why,
        other => panic!("expected a demonstrations error, got {other:?}"),
    }
}

#[test]
fn every_bad_input_is_one_clear_error() {
    let good = serde_json::to_string(&demo_set()).unwrap();
    assert!(refused("").contains("empty"));
    assert!(refused(&good[..good.len() / 2]).contains("truncated"));
    assert!(refused("[1, 2]").contains("not a demonstration file"));
    let nan = good.replacen("[2.0]", "[NaN]", 1);
    assert!(
        refused(&nan).contains("not a demonstration file") || refused(&nan).contains("non-finite")
    );
    let mut d = demo_set();
    d.episodes[0].actions[1] = vec![f64::NAN];
    assert!(d.validate().unwrap_err().contains("non-finite"));
    let mut d = demo_set();
    d.episodes[0].actions[0] = vec![2.5];
    let why = refused(&serde_json::to_string(&d).unwrap());
    assert!(
        why.contains("outside the bounds") && why.contains("step 0"),
        "{why}"
    );
    let mut d = demo_set();
    d.episodes[0].obs[1] = vec![1.0, 2.0];
    assert!(refused(&serde_json::to_string(&d).unwrap()).contains("obs has 2 values, expected 3"));
    let mut d = demo_set();
    d.episodes.clear();
    assert!(refused(&serde_json::to_string(&d).unwrap()).contains("no episodes"));
    let mut d = demo_set();
    d.version = 9;
    assert!(refused(&serde_json::to_string(&d).unwrap()).contains("version"));
    let d = demo_set();
    assert!(d
        .check_env("Pendulum-v1", 4, &[-2.0], &[2.0])
        .unwrap_err()
        .contains("dimensions"));
    assert!(d
        .check_env("MountainCarContinuous-v0", 3, &[-2.0], &[2.0])
        .is_err());
    // An invalid set is never written.
    let mut d = demo_set();
    d.episodes[0].rewards[0] = f64::INFINITY;
    let p = std::env::temp_dir().join(format!("gprl-demos-bad-{}.json", std::process::id()));
    assert!(d.write(&p).is_err());
    assert!(!p.exists());
}
