//! SVGP public API: training improves the ELBO, warm-started Adam steps, save / load round trip,
//! joint draws (shape and moments), typed errors on bad input.

use faer::Mat;
use gprl_gp::svgp::{Svgp, SvgpConfig};
use gprl_gp::{FullCovPrediction, Prediction};
use gprl_gp::{GpError, GpModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn data(n: usize) -> (Mat<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x: Mat<f64> = Mat::from_fn(n, 2, |_, _| rng.random_range(-2.0..2.0));
    let y = (0..n)
        .map(|i| (1.5 * x[(i, 0)]).sin() + 0.2 * x[(i, 1)] + 0.05 * rng.random_range(-1.0f64..1.0))
        .collect();
    (x, y)
}

#[test]
fn fit_step_save_load_sample() {
    let (x, y) = data(200);
    let cfg = SvgpConfig {
        num_inducing: 20,
        iters: 300,
        batch_size: 64,
        lr: 0.02,
        seed: 1,
        ..SvgpConfig::default()
    };
    let mut gp = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
    let rep = gp.fit(x.as_ref(), &y).unwrap();
    assert_eq!(rep.trace.len(), 300);
    assert_eq!((rep.iters, rep.n_data), (300, 200));
    assert_eq!(rep.objective_kind, gprl_gp::ObjectiveKind::NegElbo);
    assert!(
        rep.objective < rep.initial_objective - 50.0,
        "{} -> {}",
        rep.initial_objective,
        rep.objective
    );
    assert_eq!(rep.objective, -gp.elbo(x.as_ref(), &y, 200).unwrap());
    let Prediction { mean: m, var: v } = gp.predict_f(x.as_ref()).unwrap();
    let rmse =
        (m.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
    assert!(rmse < 0.15, "train RMSE {rmse}");
    assert!(v.iter().all(|&s| s >= 0.0));
    // warm start: the Adam state persists across calls
    let steps = gp.adam_steps();
    gp.step(x.subrows(0, 32), &y[..32], 200).unwrap();
    assert_eq!(gp.adam_steps(), steps + 1);
    // same seed, same model
    let mut gp2 = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
    gp2.fit(x.as_ref(), &y).unwrap();
    gp2.step(x.subrows(0, 32), &y[..32], 200).unwrap();
    assert_eq!(gp.params(), gp2.params());
    // save / load: the same parameters (noise included) and predictions, bit for bit
    let back = Svgp::from_json(&gp.to_json().unwrap()).unwrap();
    assert_eq!(back.params(), gp.params());
    assert_eq!(back.noise().to_bits(), gp.noise().to_bits());
    assert_eq!(
        back.predict_y(x.as_ref()).unwrap(),
        gp.predict_y(x.as_ref()).unwrap()
    );
    let path = std::env::temp_dir().join(format!("gprl_svgp_{}.json", std::process::id()));
    gp.save(&path).unwrap();
    let loaded = Svgp::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(loaded.params(), gp.params());
    // the reloaded model trains on exactly as the original does
    let (mut a, mut b) = (gp.clone(), back);
    a.reset_optimizer();
    b.reset_optimizer();
    a.step(x.subrows(0, 32), &y[..32], 200).unwrap();
    b.step(x.subrows(0, 32), &y[..32], 200).unwrap();
    assert_eq!(a.params(), b.params());
    let hp = gp.hyperparameters();
    let names: Vec<&str> = hp.keys().map(|n| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "kernel.inner.lengthscale[0]",
            "kernel.inner.lengthscale[1]",
            "kernel.variance",
            "likelihood.variance",
            "mean.constant",
        ]
    );
    assert!(hp.values().all(|v| v.is_finite()) && hp["kernel.variance"] > 0.0);
    assert_eq!(hp["likelihood.variance"], gp.noise());
    // joint draws over 3 points: shape, and the sample mean / covariance approach the posterior's
    let xs = x.subrows(0, 3).to_owned();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let draws = gp.sample_f(xs.as_ref(), 4000, &mut rng).unwrap();
    assert_eq!((draws.nrows(), draws.ncols()), (4000, 3));
    let FullCovPrediction { mean: mu, cov } = gp.predict_f_full_cov(xs.as_ref()).unwrap();
    for j in 0..3 {
        let mean = (0..4000).map(|k| draws[(k, j)]).sum::<f64>() / 4000.0;
        let sd = cov[(j, j)].sqrt();
        assert!(
            (mean - mu[j]).abs() < 5.0 * sd / 4000f64.sqrt() + 1e-9,
            "draw mean {mean} vs {}",
            mu[j]
        );
    }
}

#[test]
fn fixed_inducing_inputs_and_noise_stay_fixed() {
    let (x, y) = data(50);
    let cfg = SvgpConfig {
        num_inducing: 8,
        learn_inducing: false,
        learn_noise: false,
        init_noise: 0.05,
        ..SvgpConfig::default()
    };
    let mut gp = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
    let z0 = gp.unit().inducing_inputs().to_owned();
    let q0 = gp.unit().q_mu().to_vec();
    for _ in 0..5 {
        gp.step(x.as_ref(), &y, 50).unwrap();
    }
    assert_eq!(gp.unit().inducing_inputs(), z0.as_ref());
    assert!((gp.noise() - 0.05).abs() < 1e-12);
    assert_ne!(gp.unit().q_mu(), &q0[..]);
}

#[test]
fn bad_input_gives_typed_errors() {
    let (x, y) = data(30);
    assert!(matches!(
        SvgpConfig {
            num_inducing: 0,
            ..SvgpConfig::default()
        }
        .validate(),
        Err(GpError::InvalidConfig { .. })
    ));
    assert!(matches!(
        SvgpConfig {
            lr: -1.0,
            ..SvgpConfig::default()
        }
        .validate(),
        Err(GpError::InvalidConfig { .. })
    ));
    let cfg = SvgpConfig {
        num_inducing: 5,
        ..SvgpConfig::default()
    };
    assert!(matches!(
        Svgp::new(&cfg, x.as_ref(), &y[..10]),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut ynan = y.clone();
    ynan[3] = f64::NAN;
    assert!(matches!(
        Svgp::new(&cfg, x.as_ref(), &ynan),
        Err(GpError::NonFinite { .. })
    ));
    let mut gp = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
    let x3 = Mat::<f64>::zeros(4, 3);
    assert!(matches!(
        gp.predict_f(x3.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.step(x3.as_ref(), &[0.0; 4], 30),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        Svgp::from_json("{\"model\":\"svgp\"}"),
        Err(GpError::Serde(_))
    ));
    // wrong widths everywhere a user passes inputs: typed errors, never panics
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert!(matches!(
        gp.predict_f_full_cov(x3.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.predict_y(x3.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.sample_f(x3.as_ref(), 2, &mut rng),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.fit(x3.as_ref(), &[0.0; 4]),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.elbo(x3.as_ref(), &[0.0; 4], 30),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.elbo(x.as_ref(), &y[..3], 30),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut f = gp.factor().unwrap();
    assert!(matches!(
        gp.predict_f_with(&mut f, x3.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    // checked setters: the model is unchanged after a refusal
    let p0 = gp.params();
    for lr in [f64::NAN, 0.0, -0.1, f64::INFINITY] {
        assert!(matches!(gp.set_lr(lr), Err(GpError::InvalidConfig { .. })));
    }
    assert_eq!(gp.config().lr, cfg.lr);
    for noise in [f64::NAN, 0.0, -1.0, 1e-9] {
        assert!(matches!(
            gp.set_noise(noise),
            Err(GpError::InvalidConfig { .. })
        ));
    }
    let mut nan = p0.clone();
    nan[0] = f64::NAN;
    assert!(matches!(
        gp.set_params(&nan),
        Err(GpError::NonFinite { .. })
    ));
    assert!(matches!(
        gp.set_params(&p0[1..]),
        Err(GpError::ShapeMismatch { .. })
    ));
    let m = gp.num_inducing();
    let q = Mat::<f64>::identity(m, m);
    assert!(matches!(
        gp.set_variational(&vec![f64::NAN; m], q.as_ref()),
        Err(GpError::NonFinite { .. })
    ));
    assert!(matches!(
        gp.set_variational(&vec![0.0; m + 1], q.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert_eq!(gp.params(), p0);
    gp.set_lr(0.5).unwrap();
    assert_eq!(gp.config().lr, 0.5);
}

/// A precomputed `Kzz` factor gives the numbers of the plain calls, and is refused once the
/// parameters change.
#[test]
fn factored_predictions_equal_the_plain_ones() {
    let (x, y) = data(60);
    let cfg = SvgpConfig {
        num_inducing: 12,
        ..SvgpConfig::default()
    };
    let mut gp = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
    gp.step(x.as_ref(), &y, 60).unwrap();
    let mut f = gp.factor().unwrap();
    let xs = x.subrows(0, 5);
    assert_eq!(
        gp.predict_f_with(&mut f, xs).unwrap(),
        gp.predict_f(xs).unwrap()
    );
    assert_eq!(
        gp.predict_f_full_cov_with(&mut f, xs).unwrap(),
        gp.predict_f_full_cov(xs).unwrap()
    );
    gp.step(x.as_ref(), &y, 60).unwrap();
    assert!(matches!(
        gp.predict_f_with(&mut f, xs),
        Err(GpError::InvalidConfig { .. })
    ));
}

/// A gradient of a differently shaped model is refused, not read out of bounds.
#[test]
fn flat_grad_checks_the_gradient_shape() {
    let (x, y) = data(30);
    let mut small = Svgp::new(
        &SvgpConfig {
            num_inducing: 4,
            ..SvgpConfig::default()
        },
        x.as_ref(),
        &y,
    )
    .unwrap();
    let mut big = Svgp::new(
        &SvgpConfig {
            num_inducing: 9,
            ..SvgpConfig::default()
        },
        x.as_ref(),
        &y,
    )
    .unwrap();
    let g_small = small.elbo_and_grad(x.as_ref(), &y, 30).unwrap().1.clone();
    let g_big = big.elbo_and_grad(x.as_ref(), &y, 30).unwrap().1.clone();
    assert_eq!(small.flat_grad(&g_small).unwrap().len(), small.n_params());
    assert!(matches!(
        small.flat_grad(&g_big),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        big.flat_grad(&g_small),
        Err(GpError::ShapeMismatch { .. })
    ));
}
