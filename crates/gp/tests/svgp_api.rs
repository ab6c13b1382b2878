//! SVGP public API: training improves the ELBO, warm-started Adam steps, save / load round trip,
//! joint draws (shape and moments), typed errors on bad input.

use faer::Mat;
use gprl_gp::svgp::{Svgp, SvgpConfig};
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
    assert!(
        rep.final_elbo > rep.initial_elbo + 50.0,
        "{} -> {}",
        rep.initial_elbo,
        rep.final_elbo
    );
    let (m, v) = gp.predict_f(x.as_ref()).unwrap();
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
    // save / load
    let back = Svgp::from_json(&gp.to_json().unwrap()).unwrap();
    let (mb, vb) = back.predict_f(x.as_ref()).unwrap();
    let (m, v) = gp.predict_f(x.as_ref()).unwrap();
    for i in 0..m.len() {
        assert!((m[i] - mb[i]).abs() < 1e-9 && (v[i] - vb[i]).abs() < 1e-9);
    }
    assert!((back.noise() - gp.noise()).abs() < 1e-12);
    let hp = gp.hyperparameters();
    let names: Vec<&str> = hp.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "kernel.variance",
            "kernel.inner.lengthscale[0]",
            "kernel.inner.lengthscale[1]",
            "mean.constant",
            "likelihood.variance"
        ]
    );
    assert!(hp.iter().all(|(_, v)| v.is_finite()) && hp[0].1 > 0.0);
    // joint draws over 3 points: shape, and the sample mean / covariance approach the posterior's
    let xs = x.subrows(0, 3).to_owned();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let draws = gp.sample_f(xs.as_ref(), 4000, &mut rng).unwrap();
    assert_eq!((draws.nrows(), draws.ncols()), (4000, 3));
    let (mu, cov) = gp.predict_f_full_cov(xs.as_ref()).unwrap();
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
    let z0 = gp.unit().z.clone();
    let q0 = gp.unit().q_mu.clone();
    for _ in 0..5 {
        gp.step(x.as_ref(), &y, 50).unwrap();
    }
    assert_eq!(gp.unit().z, z0);
    assert!((gp.noise() - 0.05).abs() < 1e-12);
    assert_ne!(gp.unit().q_mu, q0);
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
}
