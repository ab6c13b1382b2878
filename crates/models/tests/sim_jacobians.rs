//! The SIM2GP plants: every Jacobian against central finite differences, energy conservation,
//! agreement with the gprl envs they mirror, and the "real" plants' documented behaviour.

use std::f64::consts::PI;

use gprl_control::dynamics::RewardFn;
use gprl_envs::classic::qube_swingup::{qube_reward, QubeParams, QubeSwingUp};
use gprl_envs::classic::{CartPoleSwingUp, Pendulum as PendulumEnv};
use gprl_envs::{Action, Env, EnvError, Vector};
use gprl_models::sim::{
    CartPole, CartPoleReward, Furuta, FurutaReward, Pendulum, PendulumReward, Plant, Simulator,
    SwingUpTask,
};
use gprl_models::ModelError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Central differences of `f(x)` in every direction of `x`, as a `[d_out, d_x]` matrix.
fn central_fd(x: &[f64], d_out: usize, f: &dyn Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let n = x.len();
    let mut jac = vec![0.0; d_out * n];
    for j in 0..n {
        let h = 1e-5 * x[j].abs().max(1e-3);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..d_out {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// `max |A − B| / max(|B|_col, tiny)` per column, the largest over columns.
fn col_rel_err(a: &[f64], b: &[f64], rows: usize, cols: usize) -> f64 {
    let mut worst: f64 = 0.0;
    for j in 0..cols {
        let scale = (0..rows)
            .map(|i| b[i * cols + j].abs().max(a[i * cols + j].abs()))
            .fold(0.0, f64::max)
            .max(1e-12);
        for i in 0..rows {
            worst = worst.max((a[i * cols + j] - b[i * cols + j]).abs() / scale);
        }
    }
    worst
}

fn sims() -> Vec<(Box<dyn Simulator>, &'static str)> {
    vec![
        (Box::new(Pendulum::new()), "pendulum"),
        (Box::new(CartPole::barto()), "cartpole-barto"),
        (Box::new(CartPole::mc_pilco()), "cartpole-mc-pilco"),
        (Box::new(Furuta::new()), "furuta"),
    ]
}

fn random_point(sim: &dyn Simulator, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let theta: Vec<f64> = sim
        .params()
        .iter()
        .map(|&p| {
            if p == 0.0 {
                rng.random_range(0.01..0.1)
            } else {
                p * rng.random_range(0.7..1.3)
            }
        })
        .collect();
    let s: Vec<f64> = (0..sim.state_dim())
        .map(|i| {
            if sim.angle_dims().contains(&i) {
                rng.random_range(-PI..PI)
            } else {
                rng.random_range(-2.0..2.0)
            }
        })
        .collect();
    let (_, hi) = sim.action_bounds();
    let a = hi.iter().map(|h| h * rng.random_range(-0.8..0.8)).collect();
    (theta, s, a)
}

#[test]
fn every_jacobian_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (sim, name) in sims() {
        let (ds, da, dp) = (sim.state_dim(), sim.action_dim(), sim.param_dim());
        for _ in 0..20 {
            let (theta, s, a) = random_point(sim.as_ref(), &mut rng);
            let mut next = vec![0.0; ds];
            let (mut jt, mut js, mut ja) =
                (vec![0.0; ds * dp], vec![0.0; ds * ds], vec![0.0; ds * da]);
            sim.step_jacobians(&theta, &s, &a, &mut next, &mut jt, &mut js, &mut ja)
                .unwrap();
            let mut plain = vec![0.0; ds];
            sim.step(&theta, &s, &a, &mut plain).unwrap();
            for (x, y) in next.iter().zip(&plain) {
                assert!((x - y).abs() <= 1e-14 * (1.0 + y.abs()), "{name}: value");
            }
            let step = |th: &[f64], st: &[f64], ac: &[f64]| {
                let mut n = vec![0.0; ds];
                sim.step(th, st, ac, &mut n).unwrap();
                n
            };
            let ft = central_fd(&theta, ds, &|x| step(x, &s, &a));
            let fs = central_fd(&s, ds, &|x| step(&theta, x, &a));
            let fa = central_fd(&a, ds, &|x| step(&theta, &s, x));
            for (what, j, f, cols) in [
                ("θ", &jt, &ft, dp),
                ("s", &js, &fs, ds),
                ("a", &ja, &fa, da),
            ] {
                let e = col_rel_err(j, f, ds, cols);
                assert!(
                    e < 1e-6,
                    "{name}: ∂f/∂{what} rel err {e:e} at θ {theta:?} s {s:?} a {a:?}"
                );
            }
            // Empty outputs mean "not needed" and give the same next state.
            let mut n2 = vec![0.0; ds];
            sim.step_jacobians(&theta, &s, &a, &mut n2, &mut [], &mut js, &mut [])
                .unwrap();
            assert_eq!(n2, next, "{name}");
        }
    }
}

#[test]
fn wrong_sizes_are_typed_errors() {
    let sim = Furuta::new();
    let th = sim.params().to_vec();
    let mut next = vec![0.0; 4];
    let bad = [
        sim.step(&th[..4], &[0.0; 4], &[0.0], &mut next),
        sim.step(&th, &[0.0; 3], &[0.0], &mut next),
        sim.step(&th, &[0.0; 4], &[0.0; 2], &mut next),
        sim.step(&th, &[0.0; 4], &[0.0], &mut [0.0; 5]),
        sim.step_jacobians(
            &th,
            &[0.0; 4],
            &[0.0],
            &mut next,
            &mut [0.0; 3],
            &mut [],
            &mut [],
        ),
    ];
    for r in bad {
        assert!(matches!(r, Err(ModelError::ShapeMismatch { .. })), "{r:?}");
    }
}

#[test]
fn frictionless_unforced_energy_is_conserved_with_rk4() {
    // MC-PILCO cart-pole, b = 0, u = 0: 2 s of swinging.
    let cp = CartPole::mc_pilco();
    let th = [0.5, 0.5, 0.5, 0.0];
    let mut s = vec![0.1, 0.5, 2.0, 1.0];
    let e0 = cp.energy(&th, &s);
    let mut worst: f64 = 0.0;
    for _ in 0..40 {
        let mut n = vec![0.0; 4];
        cp.step(&th, &s, &[0.0], &mut n).unwrap();
        s = n;
        worst = worst.max((cp.energy(&th, &s) - e0).abs());
    }
    let scale = 0.5 * 9.81 * 0.25; // m_p g l/2
    assert!(worst < 1e-6 * scale, "cart-pole energy drift {worst:e}");
    // Furuta, D_r = D_p = 0, R_m huge (no motor torque, no back-EMF): 2 s.
    let fu = Furuta::new();
    let th = [0.0, 0.0, 0.024, 0.129, 1e15];
    let mut s = vec![0.0, 2.0, 1.0, -3.0];
    let e0 = Furuta::energy(&th, &s);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let mut n = vec![0.0; 4];
        fu.step(&th, &s, &[0.0], &mut n).unwrap();
        s = n;
        worst = worst.max((Furuta::energy(&th, &s) - e0).abs());
    }
    let scale = 0.5 * 0.024 * 9.81 * 0.129;
    assert!(worst < 5e-5 * scale, "furuta energy drift {worst:e}");
    // Pendulum: semi-implicit Euler (Gymnasium's) keeps the energy bounded, not exact.
    let pe = Pendulum::new();
    let th = [1.0, 1.0, 0.0, 1.0];
    let mut s = vec![2.5, 0.0];
    let e0 = Pendulum::energy(&th, &s);
    for _ in 0..100 {
        let mut n = vec![0.0; 2];
        pe.step(&th, &s, &[0.0], &mut n).unwrap();
        s = n;
        let e = Pendulum::energy(&th, &s);
        assert!((e - e0).abs() < 0.1 * 5.0, "pendulum energy {e} vs {e0}");
    }
    // Damping removes energy.
    let cp_b = [0.5, 0.5, 0.5, 0.1];
    let s0 = vec![0.0, 1.0, 2.0, 0.0];
    let mut n = vec![0.0; 4];
    cp.step(&cp_b, &s0, &[0.0], &mut n).unwrap();
    assert!(cp.energy(&cp_b, &n) < cp.energy(&cp_b, &s0));
}

#[test]
fn qube_env_and_furuta_simulator_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..20 {
        let params = if k % 2 == 0 {
            QubeParams::default()
        } else {
            QubeParams {
                arm_damping: 0.002,
                pendulum_damping: 0.0003,
                pendulum_mass: 0.03,
                pendulum_length: 0.1,
                motor_resistance: 11.0,
            }
        };
        let sim = Furuta::with_params(params.to_array());
        let mut env = QubeSwingUp::new(params.clone()).unwrap();
        env.reset(Some(k)).unwrap();
        let s: Vec<f64> = vec![
            rng.random_range(-PI..PI),
            rng.random_range(-PI..PI),
            rng.random_range(-5.0..5.0),
            rng.random_range(-10.0..10.0),
        ];
        let v = rng.random_range(-5.0..5.0);
        env.set_state(&s).unwrap();
        let step = env.step(&Action::Continuous(Vector::from([v]))).unwrap();
        let mut next = vec![0.0; 4];
        sim.step(sim.params(), &s, &[v], &mut next).unwrap();
        for (a, b) in env.state().iter().zip(&next) {
            assert!((a - b).abs() < 1e-12, "{:?} vs {next:?}", env.state());
        }
        let r = FurutaReward.reward(&s, &[v], &next);
        assert!((r - step.reward).abs() < 1e-12);
    }
}

#[test]
fn barto_cartpole_is_cartpole_swingup_v0() {
    let sim = CartPole::barto();
    let mut env = CartPoleSwingUp::default();
    env.reset(Some(0)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let s = vec![
            rng.random_range(-1.0..1.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-PI..PI),
            rng.random_range(-3.0..3.0),
        ];
        let a = rng.random_range(-1.0..1.0);
        env.set_state(&s).unwrap();
        env.step(&Action::Continuous(Vector::from([a]))).unwrap();
        let mut next = vec![0.0; 4];
        sim.step_nominal(&s, &[a], &mut next).unwrap();
        for (x, y) in env.state().iter().zip(&next) {
            assert!((x - y).abs() < 1e-12, "{:?} vs {next:?}", env.state());
        }
    }
}

#[test]
fn nominal_pendulum_is_gymnasium_pendulum_v1() {
    // Actions exactly representable in float32, so Gymnasium's float32 torque term is exact.
    let sim = Pendulum::new();
    let mut env = PendulumEnv::default();
    env.reset(Some(0)).unwrap();
    for (s, u) in [
        ([0.3, -1.0], 0.5),
        ([2.9, 4.0], -1.25),
        ([-1.0, 0.0], 2.0),
        ([3.1, 7.9], 1.0),
    ] {
        env.set_state(&s).unwrap();
        let step = env.step(&Action::Continuous(Vector::from([u]))).unwrap();
        let mut next = vec![0.0; 2];
        sim.step_nominal(&s, &[u], &mut next).unwrap();
        for (x, y) in env.state().iter().zip(&next) {
            assert!((x - y).abs() < 1e-12, "{:?} vs {next:?}", env.state());
        }
        let r = PendulumReward.reward(&s, &[u], &next);
        assert!((r - step.reward).abs() < 1e-9, "{r} vs {}", step.reward);
    }
}

#[test]
fn rewards_and_solve_rules() {
    let cp = CartPoleReward {
        pole_length: 0.5,
        width: 0.5,
    };
    assert!((cp.reward(&[0.0; 4], &[0.0], &[0.0, 0.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
    assert!((cp.reward(&[0.0; 4], &[0.0], &[0.0, 0.0, PI, 0.0]) - (-2.0f64).exp()).abs() < 1e-12);
    assert!(
        (FurutaReward.reward(&[0.0; 4], &[0.0], &[0.0, 2.0 * PI, 0.0, 0.0]) - 1.0).abs() < 1e-12
    );
    let want = (-(0.3 + 0.02 * 9.0 + 0.004 * 4.0f64)).exp();
    assert!((FurutaReward.reward(&[0.0; 4], &[2.0], &[1.0, 0.0, 3.0, 0.0]) - want).abs() < 1e-12);
    assert!((qube_reward([0.0, PI, 0.0, 0.0], 0.0) - (-PI * PI).exp()).abs() < 1e-9);
    assert!(cp.is_upright(&[0.2, 5.0, 2.0 * PI + 0.1, 3.0]));
    assert!(!cp.is_upright(&[0.4, 0.0, 0.0, 0.0]));
    assert!(!cp.is_upright(&[0.0, 0.0, 0.25, 0.0]));
    assert!(PendulumReward.is_upright(&[-0.19, 0.0]));
    assert!(
        FurutaReward.is_upright(&[3.0, -0.1, 0.0, 0.0]),
        "furuta: the arm may sit anywhere"
    );
    assert!(!FurutaReward.is_upright(&[0.0, 0.3, 0.0, 0.0]));
    // Solved: upright over the last ⌈1/dt⌉ = 20 states at dt = 0.05.
    let mut ep: Vec<f64> = Vec::new();
    for t in 0..60 {
        let th = if t < 40 { PI } else { 0.05 };
        ep.extend_from_slice(&[0.0, 0.0, th, 0.0]);
    }
    assert!(cp.solved(&ep, 0.05).unwrap());
    assert!(
        !cp.solved(&ep, 0.02).unwrap(),
        "50 states needed at dt = 0.02"
    );
    assert!(!cp.solved(&ep[..4 * 10], 0.05).unwrap(), "too short");
    assert!(cp.solved(&ep[..5], 0.05).is_err());
    assert!(cp.solved(&ep, 0.0).is_err());
}

#[test]
fn plants_are_envs_with_reproducible_seeded_resets() {
    for plant in [
        Plant::pendulum_swingup(),
        Plant::cartpole_swingup(),
        Plant::furuta_swingup(),
    ] {
        let name = plant.id().to_string();
        let mut env: Box<dyn Env> = Box::new(plant.clone());
        assert!(matches!(
            env.step(&Action::Continuous(Vector::from([0.0]))),
            Err(EnvError::NeedsReset { .. })
        ));
        let a = env.reset(Some(7)).unwrap();
        let b = env.reset(Some(7)).unwrap();
        let c = env.reset(Some(8)).unwrap();
        assert_eq!(a, b, "{name}");
        assert_ne!(a, c, "{name}");
        let sim = plant.nominal_simulator();
        assert_eq!(a.len(), sim.state_dim());
        // Hanging down at rest, up to the N(0, 0.01²) noise.
        let down = sim.angle_dims().last().copied().unwrap_or(0);
        assert!((a[down] - PI).abs() < 0.05, "{name}: {a:?}");
        assert_eq!(env.max_episode_steps(), Some(plant.episode_steps()));
        assert_eq!(env.dt(), sim.dt());
        let u_max = plant.u_max();
        assert!(env
            .step(&Action::Continuous(Vector::from([1.5 * u_max])))
            .is_err());
        let snap = env.boxed_clone();
        let mut ret = 0.0;
        let mut states = Vec::new();
        for t in 0..plant.episode_steps() {
            let s = env
                .step(&Action::Continuous(Vector::from([
                    u_max * (t as f64 * 0.3).sin()
                ])))
                .unwrap();
            ret += s.reward;
            states.extend_from_slice(&s.obs);
            assert_eq!(s.truncated, t + 1 == plant.episode_steps(), "{name}");
            assert!(!s.terminated);
        }
        assert!(ret.is_finite());
        assert!(
            env.step(&Action::Continuous(Vector::from([0.0]))).is_err(),
            "{name}: after the limit"
        );
        assert!(
            !plant.solved(&states).unwrap(),
            "{name}: an open-loop sine does not balance"
        );
        let mut again = snap.boxed_clone();
        let s1 = again
            .step(&Action::Continuous(Vector::from([0.5 * u_max])))
            .unwrap();
        let s2 = snap
            .boxed_clone()
            .step(&Action::Continuous(Vector::from([0.5 * u_max])))
            .unwrap();
        assert_eq!(s1, s2);
        let f = env.render();
        assert_eq!(f.rgb.len(), (f.width * f.height * 3) as usize);
        // True parameters are off the nominal ones.
        for (t, n) in plant.true_params().iter().zip(sim.params()) {
            if *n != 0.0 {
                let r = t / n;
                assert!(
                    (0.5..=0.8).contains(&r) || (1.2..=1.5).contains(&r),
                    "{name}: ratio {r}"
                );
            } else {
                assert!(*t > 0.0);
            }
        }
    }
}

#[test]
fn without_unmodelled_effects_the_plant_is_the_simulator_at_true_params() {
    for plant in [
        Plant::pendulum_swingup(),
        Plant::cartpole_swingup(),
        Plant::furuta_swingup(),
    ] {
        let clean = plant.clone().without_unmodelled_effects();
        assert_eq!(clean.coulomb_friction().0, 0.0);
        assert_eq!(clean.dead_zone_fraction(), 0.0);
        let mut env = clean.clone();
        env.reset(Some(1)).unwrap();
        let s = env.state();
        let u = 0.05 * plant.u_max();
        env.step(&Action::Continuous(Vector::from([u]))).unwrap();
        let mut next = vec![0.0; s.len()];
        plant
            .nominal_simulator()
            .step(plant.true_params(), &s, &[u], &mut next)
            .unwrap();
        assert_eq!(env.state(), next, "{}", plant.id());
    }
}

#[test]
fn dead_zone_and_coulomb_friction_behave_as_documented() {
    let plant = Plant::cartpole_swingup();
    assert_eq!(plant.dead_zone_fraction(), 0.1);
    assert_eq!(plant.applied_input(0.99), 0.0);
    assert_eq!(plant.applied_input(-1.0), 0.0);
    assert!((plant.applied_input(10.0) - 10.0).abs() < 1e-12);
    assert!((plant.applied_input(5.5) - 5.0).abs() < 1e-12);
    // A command inside the dead zone moves the plant exactly as no command does.
    let step_with = |p: &Plant, s: &[f64], u: f64| {
        let mut e = p.clone();
        e.reset(Some(0)).unwrap();
        e.set_state(s).unwrap();
        e.step(&Action::Continuous(Vector::from([u]))).unwrap();
        e.state()
    };
    let s0 = [0.0, 1.0, PI, 0.0];
    assert_eq!(step_with(&plant, &s0, 0.9), step_with(&plant, &s0, 0.0));
    // Coulomb friction 0.5 N on a cart moving at 1 m/s (tanh(1/0.05) ≈ 1): with the pole hanging
    // at rest the cart's effective mass is M − ¾ m_p, so the friction takes about
    // 0.5 · 0.05 / (M − ¾ m_p) m/s off the speed in one step.
    let clean = plant.clone().without_unmodelled_effects();
    let dv = step_with(&clean, &s0, 0.0)[1] - step_with(&plant, &s0, 0.0)[1];
    let (mc, mp) = (plant.true_params()[0], plant.true_params()[1]);
    let want = 0.5 * 0.05 / (mc + mp - 0.75 * mp);
    assert!((dv / want - 1.0).abs() < 0.1, "Δẋ {dv} vs {want}");
    // Friction on the pendulum pivot and the Furuta arm slows them too.
    for p in [Plant::pendulum_swingup(), Plant::furuta_swingup()] {
        let s: Vec<f64> = if p.true_params().len() == 4 {
            vec![PI, 1.0]
        } else {
            vec![0.0, PI, 5.0, 0.0]
        };
        let vel = if s.len() == 2 { 1 } else { 2 };
        let clean = p.clone().without_unmodelled_effects();
        let fast = step_with(&clean, &s, 0.0)[vel];
        let slow = step_with(&p, &s, 0.0)[vel];
        assert!(slow < fast, "{}: {slow} vs {fast}", p.id());
    }
}

#[test]
fn the_real_furuta_plant_swings_up_at_5_volts() {
    // An open-loop ±5 V square wave at 12 rad/s (switched off once the pendulum is above the
    // horizontal) lifts the pendulum to within 18° of upright in about a second, dead zone and
    // Coulomb friction included: the task is feasible under the voltage bound.
    let mut p = Plant::furuta_swingup();
    p.reset(Some(0)).unwrap();
    let mut best: f64 = -1.0;
    for t in 0..100 {
        let s = p.state();
        let u = if s[1].cos() > 0.0 {
            0.0
        } else {
            5.0 * (12.0 * t as f64 * 0.02).sin().signum()
        };
        p.step(&Action::Continuous(Vector::from([u]))).unwrap();
        best = best.max(p.state()[1].cos());
    }
    assert!(best > 0.95, "best cos α {best}");
}
