//! The two baseline dynamics models (PILCO-style GP, PETS-style ensemble) on a damped pendulum:
//! one-step accuracy and calibration on held-out data, pathwise-sample moments against the exact
//! posterior, sample consistency, seeded reproducibility, typed errors, the effective dimension.

use std::f64::consts::PI;

use gprl_models::{
    DynamicsModel, Encoding, Ensemble, EnsembleConfig, GpDynamics, GpDynamicsConfig, ModelError,
    Transitions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const NOISE_SD: f64 = 0.003;

/// A damped, driven pendulum `θ̈ = −(g/l) sin θ − b θ̇ + u` (semi-implicit Euler, dt = 0.05)
/// from uniformly random states and actions, with Gaussian observation noise on `s'`.
fn pendulum(n: usize, seed: u64) -> Transitions {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Transitions::new(2, 1);
    let dt = 0.05;
    for _ in 0..n {
        let th = rng.random_range(-PI..PI);
        let om = rng.random_range(-3.0..3.0);
        let u = rng.random_range(-2.0..2.0);
        let om2 = om + dt * (-9.81 * f64::sin(th) - 0.5 * om + u);
        let th2 = th + dt * om2;
        let e1: f64 = rng.sample(StandardNormal);
        let e2: f64 = rng.sample(StandardNormal);
        t.push(&[th, om], &[u], &[th2 + NOISE_SD * e1, om2 + NOISE_SD * e2])
            .unwrap();
    }
    t
}

fn encoding() -> Encoding {
    Encoding::new(2, 1, &[0]).unwrap()
}

fn gp_model() -> GpDynamics {
    GpDynamics::new(GpDynamicsConfig::new(encoding())).unwrap()
}

fn ensemble_config() -> EnsembleConfig {
    let mut cfg = EnsembleConfig::new(encoding());
    cfg.hidden = vec![64, 64];
    cfg.epochs = 150;
    cfg
}

/// One-step RMSE of the predicted mean and the fraction of held-out `s'` entries inside the
/// central 95 % interval.
fn rmse_and_coverage(model: &dyn DynamicsModel, test: &Transitions) -> (f64, f64) {
    let (k, ds) = (test.len(), test.state_dim);
    let mut mean = vec![0.0; k * ds];
    let mut cov = vec![0.0; k * ds * ds];
    model
        .predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    let (mut se, mut inside) = (0.0, 0usize);
    for i in 0..k {
        for o in 0..ds {
            let e = mean[i * ds + o] - test.next[i * ds + o];
            let var = cov[i * ds * ds + o * ds + o];
            assert!(var > 0.0 && var.is_finite());
            se += e * e;
            if e.abs() <= 1.96 * var.sqrt() {
                inside += 1;
            }
        }
    }
    (
        (se / (k * ds) as f64).sqrt(),
        inside as f64 / (k * ds) as f64,
    )
}

fn sample_next(m: &dyn gprl_control::dynamics::StateModel, s: &[f64], a: &[f64]) -> Vec<f64> {
    let mut next = vec![0.0; s.len()];
    let mut r = vec![0.0; s.len() / 2];
    m.predict(s, a, &mut next, &mut r).unwrap();
    next
}

#[test]
fn gp_fits_the_pendulum_and_is_calibrated() {
    let (train, test) = (pendulum(150, 1), pendulum(100, 2));
    let mut gp = gp_model();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let summary = gp.fit(&train, &mut rng).unwrap();
    assert!(summary.objective.is_finite() && summary.iterations > 0);
    let (rmse, cover) = rmse_and_coverage(&gp, &test);
    eprintln!(
        "gp: rmse {rmse:.5}, coverage {cover:.3}, noise {:?}",
        gp.noise_var()
    );
    assert!(rmse < 0.01, "rmse {rmse}");
    assert!((0.8..=1.0).contains(&cover), "coverage {cover}");
    // the mean model agrees with predict's mean
    let mm = gp.mean_model().unwrap();
    let next = sample_next(mm.as_ref(), &test.states, &test.actions);
    let mut mean = vec![0.0; next.len()];
    let mut cov = vec![0.0; next.len() * 2];
    gp.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    for (a, b) in next.iter().zip(&mean) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let d = gp.effective_dim(&train).unwrap();
    eprintln!("gp: d̃ = {d:.3}");
    assert!(
        d.is_finite() && d >= 0.0 && d <= 2.0 * train.len() as f64,
        "{d}"
    );
}

#[test]
fn gp_pathwise_samples_match_the_exact_posterior_moments() {
    let train = pendulum(30, 3);
    let mut cfg = GpDynamicsConfig::new(encoding());
    cfg.num_features = 64;
    let mut gp = GpDynamics::new(cfg).unwrap();
    gp.fit(&train, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    // test points: two near the data, three elsewhere
    let test = pendulum(5, 4);
    let (k, ds) = (test.len(), 2);
    let mut mean = vec![0.0; k * ds];
    let mut cov = vec![0.0; k * ds * ds];
    gp.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    let noise = gp.noise_var();
    let draws = 3000;
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut sum = vec![0.0; k * ds];
    let mut sum2 = vec![0.0; k * ds];
    for _ in 0..draws {
        let f = gp.sample(&mut rng).unwrap();
        let next = sample_next(f.as_ref(), &test.states, &test.actions);
        for i in 0..k * ds {
            let c = next[i] - mean[i];
            sum[i] += c;
            sum2[i] += c * c;
        }
    }
    for i in 0..k * ds {
        let o = i % ds;
        let var_f = cov[(i / ds) * ds * ds + o * ds + o] - noise[o];
        let m = sum[i] / draws as f64;
        let v = sum2[i] / draws as f64 - m * m;
        let tol_m = 5.0 * (var_f / draws as f64).sqrt() + 1e-12;
        assert!(m.abs() < tol_m, "point {i}: mean offset {m} (tol {tol_m})");
        assert!(
            (v - var_f).abs() < 0.15 * var_f + 1e-12,
            "point {i}: sample var {v} vs exact {var_f}"
        );
    }
}

#[test]
fn gp_samples_are_consistent_and_seeded() {
    let train = pendulum(60, 5);
    let test = pendulum(7, 6);
    let mut a = gp_model();
    let mut b = gp_model();
    a.fit(&train, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    b.fit(&train, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let fa = a.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let fb = b.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let y1 = sample_next(fa.as_ref(), &test.states, &test.actions);
    let y2 = sample_next(fa.as_ref(), &test.states, &test.actions);
    assert_eq!(y1, y2, "same sample, same input, same output");
    assert_eq!(y1, sample_next(fb.as_ref(), &test.states, &test.actions));
    // rows are independent of their batch
    let one = sample_next(fa.as_ref(), &test.states[2..4], &test.actions[1..2]);
    assert_eq!(&one[..], &y1[2..4]);
    // another draw is another function
    let fc = a.sample(&mut ChaCha8Rng::seed_from_u64(4)).unwrap();
    assert_ne!(y1, sample_next(fc.as_ref(), &test.states, &test.actions));
}

#[test]
fn gp_subsamples_above_max_points() {
    let mut cfg = GpDynamicsConfig::new(encoding());
    cfg.max_points = 40;
    let mut gp = GpDynamics::new(cfg).unwrap();
    gp.fit(&pendulum(100, 7), &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    assert_eq!(gp.n_train(), 40);
    let (rmse, _) = rmse_and_coverage(&gp, &pendulum(50, 8));
    assert!(rmse < 0.1, "{rmse}");
}

#[test]
fn ensemble_fits_the_pendulum_and_is_calibrated() {
    let (train, test) = (pendulum(300, 11), pendulum(100, 12));
    let mut ens = Ensemble::new(ensemble_config()).unwrap();
    let summary = ens.fit(&train, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert!(summary.objective.is_finite() && summary.iterations > 0);
    let (rmse, cover) = rmse_and_coverage(&ens, &test);
    eprintln!(
        "ensemble: rmse {rmse:.5}, coverage {cover:.3}, epochs {}, noise {:?}",
        summary.iterations,
        ens.noise_var()
    );
    assert!(rmse < 0.02, "rmse {rmse}");
    assert!((0.8..=1.0).contains(&cover), "coverage {cover}");
    let d = ens.effective_dim(&train).unwrap();
    eprintln!("ensemble: d̃ = {d:.3}");
    assert!(d.is_finite() && d >= 0.0 && d <= train.len() as f64, "{d}");
    assert!(d <= 2.0 * (ens.config().members - 1) as f64 + 1e-9, "{d}");
}

#[test]
fn ensemble_samples_are_members_consistent_and_seeded() {
    let train = pendulum(80, 13);
    let test = pendulum(6, 14);
    let mut cfg = ensemble_config();
    cfg.epochs = 10;
    let mut a = Ensemble::new(cfg.clone()).unwrap();
    let mut b = Ensemble::new(cfg).unwrap();
    a.fit(&train, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    b.fit(&train, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    let (k, ds) = (test.len(), 2);
    let (mut ma, mut ca) = (vec![0.0; k * ds], vec![0.0; k * ds * ds]);
    let (mut mb, mut cb) = (vec![0.0; k * ds], vec![0.0; k * ds * ds]);
    a.predict(&test.states, &test.actions, &mut ma, &mut ca)
        .unwrap();
    b.predict(&test.states, &test.actions, &mut mb, &mut cb)
        .unwrap();
    assert_eq!((ma.clone(), ca), (mb, cb), "same seed, same model");
    let fa = a.sample(&mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let fb = b.sample(&mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let y1 = sample_next(fa.as_ref(), &test.states, &test.actions);
    assert_eq!(y1, sample_next(fa.as_ref(), &test.states, &test.actions));
    assert_eq!(y1, sample_next(fb.as_ref(), &test.states, &test.actions));
    // a sample is one of the members; the mean model is their average and predict's mean
    let members: Vec<Vec<f64>> = (0..5)
        .map(|e| sample_next(a.member(e).unwrap().as_ref(), &test.states, &test.actions))
        .collect();
    assert!(members.contains(&y1));
    assert!(a.member(5).is_none());
    let mean = sample_next(
        a.mean_model().unwrap().as_ref(),
        &test.states,
        &test.actions,
    );
    for (i, (m, p)) in mean.iter().zip(&ma).enumerate() {
        let avg = members.iter().map(|y| y[i]).sum::<f64>() / 5.0;
        assert!((m - avg).abs() < 1e-12 && (m - p).abs() < 1e-12);
    }
    // rows are independent of their batch
    let one = sample_next(fa.as_ref(), &test.states[4..6], &test.actions[2..3]);
    assert_eq!(&one[..], &y1[4..6]);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let train = pendulum(20, 15);
    let mut cfg = ensemble_config();
    cfg.epochs = 2;
    let models: Vec<Box<dyn DynamicsModel>> =
        vec![Box::new(gp_model()), Box::new(Ensemble::new(cfg).unwrap())];
    for mut m in models {
        let rng = &mut ChaCha8Rng::seed_from_u64(0);
        let (mut mean, mut cov) = (vec![0.0; 2], vec![0.0; 4]);
        // before a fit
        assert!(matches!(
            m.predict(&[0.0, 0.0], &[0.0], &mut mean, &mut cov),
            Err(ModelError::NotFitted { .. })
        ));
        assert!(matches!(m.sample(rng), Err(ModelError::NotFitted { .. })));
        // empty data
        assert!(matches!(
            m.fit(&Transitions::new(2, 1), rng),
            Err(ModelError::InvalidConfig { .. })
        ));
        // NaN (pushed behind the data set's back)
        let mut bad = train.clone();
        bad.states[3] = f64::NAN;
        assert!(matches!(
            m.fit(&bad, rng),
            Err(ModelError::NonFinite { .. })
        ));
        // wrong dimensions and ragged arrays
        assert!(matches!(
            m.fit(&Transitions::new(3, 1), rng),
            Err(ModelError::ShapeMismatch { .. })
        ));
        let mut ragged = train.clone();
        ragged.actions.pop();
        assert!(matches!(
            m.fit(&ragged, rng),
            Err(ModelError::ShapeMismatch { .. })
        ));

        m.fit(&train, rng).unwrap();
        assert!(matches!(
            m.predict(&[0.0, 0.0, 1.0], &[0.0], &mut mean, &mut cov),
            Err(ModelError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            m.predict(&[0.0, 0.0], &[0.0], &mut mean, &mut cov[..3]),
            Err(ModelError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            m.predict(&[0.0, f64::NAN], &[0.0], &mut mean, &mut cov),
            Err(ModelError::NonFinite { .. })
        ));
        let f = m.sample(rng).unwrap();
        let (mut next, mut r) = (vec![0.0; 2], vec![0.0; 1]);
        assert!(matches!(
            f.predict(&[0.0, 0.0], &[0.0, 1.0], &mut next, &mut r),
            Err(gprl_control::ControlError::ShapeMismatch { .. })
        ));
        let d = m.effective_dim(&train).unwrap();
        assert!(d.is_finite() && d >= 0.0, "{}: {d}", m.name());
        assert!(matches!(
            m.effective_dim(&Transitions::new(1, 1)),
            Err(ModelError::ShapeMismatch { .. })
        ));
    }
    // configurations
    let mut c = GpDynamicsConfig::new(encoding());
    c.num_features = 0;
    assert!(matches!(
        GpDynamics::new(c),
        Err(ModelError::InvalidConfig { .. })
    ));
    let mut c = ensemble_config();
    c.holdout_ratio = 1.5;
    assert!(matches!(
        Ensemble::new(c),
        Err(ModelError::InvalidConfig { .. })
    ));
}

/// Throughput of the planners' hot path (`StateModel::predict` on `K = 256` rows), for the
/// design note: `cargo test -p gprl-models --test baselines -- --ignored --nocapture`.
#[test]
#[ignore = "timing probe"]
fn hot_path_timing() {
    let train = pendulum(500, 21);
    let batch = pendulum(256, 22);
    let mut gp = gp_model();
    gp.fit(&train, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let mut cfg = EnsembleConfig::new(encoding());
    cfg.epochs = 5;
    let mut ens = Ensemble::new(cfg).unwrap();
    ens.fit(&train, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let models: [(&str, &dyn DynamicsModel); 2] =
        [("gp (N=500, F=512)", &gp), ("ensemble 3x200", &ens)];
    for (name, m) in models {
        for (kind, f) in [
            (
                "sample",
                m.sample(&mut ChaCha8Rng::seed_from_u64(1)).unwrap(),
            ),
            ("mean", m.mean_model().unwrap()),
        ] {
            let (mut next, mut r) = (vec![0.0; 512], vec![0.0; 256]);
            let reps = 20;
            let t = std::time::Instant::now();
            for _ in 0..reps {
                f.predict(&batch.states, &batch.actions, &mut next, &mut r)
                    .unwrap();
            }
            let us = t.elapsed().as_secs_f64() * 1e6 / (reps * 256) as f64;
            eprintln!("{name} {kind}: {us:.2} µs per row");
        }
    }
}
