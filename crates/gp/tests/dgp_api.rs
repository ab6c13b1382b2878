//! Deep GP public API: training improves the ELBO, mixture predictions, per-layer curves,
//! joint draws, save / load round trip, typed errors.

use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::Prediction;
use gprl_gp::{GpError, GpModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn fit_predict_sample_save_load() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = 120;
    let x: Mat<f64> = Mat::from_fn(n, 3, |_, _| rng.random_range(-2.0..2.0));
    let y: Vec<f64> = (0..n)
        .map(|i| x[(i, 0)].sin() + 0.3 * x[(i, 1)] * x[(i, 2)])
        .collect();
    let cfg = DeepGpConfig {
        num_layers: 3,
        hidden_units: 2,
        num_inducing: 16,
        num_samples: 4,
        iters: 150,
        batch_size: 40,
        lr: 0.02,
        seed: 3,
        ..DeepGpConfig::default()
    };
    let mut gp = DeepGp::new(&cfg, x.as_ref(), &y).unwrap();
    assert_eq!(gp.layers().len(), 3);
    assert_eq!(gp.layers()[0].len(), 2);
    // the 3 -> 2 hidden layer starts at a PCA projection: orthonormal weight vectors, bias 0
    let w: Vec<Vec<f64>> = gp.layers()[0].iter().map(|u| u.mean().params()).collect();
    let dot = |a: &[f64], b: &[f64]| (0..3).map(|k| a[k] * b[k]).sum::<f64>();
    assert!((dot(&w[0], &w[0]) - 1.0).abs() < 1e-9 && (dot(&w[1], &w[1]) - 1.0).abs() < 1e-9);
    assert!(dot(&w[0], &w[1]).abs() < 1e-9 && w[0][3] == 0.0);
    let rep = gp.fit(x.as_ref(), &y).unwrap();
    assert!(
        rep.objective < rep.initial_objective,
        "{} -> {}",
        rep.initial_objective,
        rep.objective
    );
    assert_eq!(rep.trace.len(), 150);
    assert!(rep
        .hyperparameters
        .contains_key("layer0.unit1.kernel.variance"));
    assert_eq!(rep.hyperparameters, gp.hyperparameters());
    let Prediction { mean: m, var: v } = gp.predict_f(x.as_ref()).unwrap();
    assert!(v.iter().all(|&s| s >= 0.0) && m.iter().all(|s| s.is_finite()));
    let Prediction { mean: m2, .. } = gp.predict_f(x.as_ref()).unwrap();
    assert_eq!(m, m2, "predictions are repeatable");
    let layers = gp.predict_layers(x.subrows(0, 5)).unwrap();
    assert_eq!(layers.len(), 3);
    assert_eq!(layers[2].len(), 1);
    let draws = gp.sample_f(x.subrows(0, 4), 3, &mut rng).unwrap();
    assert_eq!((draws.nrows(), draws.ncols()), (3, 4));
    assert!(gp
        .log_predictive_density(x.as_ref(), &y)
        .unwrap()
        .is_finite());
    // save / load: the same parameters (noise included) and predictions, bit for bit
    let back = DeepGp::from_json(&gp.to_json().unwrap()).unwrap();
    assert_eq!(back.params(), gp.params());
    assert_eq!(back.noise().to_bits(), gp.noise().to_bits());
    let Prediction { mean: mb, var: vb } = back.predict_f(x.as_ref()).unwrap();
    assert_eq!((&m, &v), (&mb, &vb));
    assert_eq!(
        back.predict_y(x.subrows(0, 7)).unwrap(),
        gp.predict_y(x.subrows(0, 7)).unwrap()
    );
    assert_eq!(
        back.elbo(x.as_ref(), &y, n).unwrap().to_bits(),
        gp.elbo(x.as_ref(), &y, n).unwrap().to_bits()
    );
    // checked setters and widths
    assert!(matches!(
        gp.set_lr(f64::NAN),
        Err(GpError::InvalidConfig { .. })
    ));
    assert!(matches!(
        gp.set_noise(-1.0),
        Err(GpError::InvalidConfig { .. })
    ));
    let mut p = gp.params();
    p[3] = f64::INFINITY;
    assert!(matches!(gp.set_params(&p), Err(GpError::NonFinite { .. })));
    let x5 = Mat::<f64>::zeros(4, 5);
    assert!(matches!(
        gp.sample_f(x5.as_ref(), 2, &mut rng),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.predict_f_full_cov(x5.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.predict_layers(x5.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.fit(x5.as_ref(), &[0.0; 4]),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.step(x5.as_ref(), &[0.0; 4], 4),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        DeepGpConfig {
            num_samples: 0,
            ..DeepGpConfig::default()
        }
        .validate(),
        Err(GpError::InvalidConfig { .. })
    ));
    assert!(matches!(
        gp.predict_f(Mat::<f64>::zeros(2, 5).as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
}
