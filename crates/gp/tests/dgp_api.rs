//! Deep GP public API: training improves the ELBO, mixture predictions, per-layer curves,
//! joint draws, save / load round trip, typed errors.

use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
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
    let w: Vec<Vec<f64>> = gp.layers()[0].iter().map(|u| u.mean.params()).collect();
    let dot = |a: &[f64], b: &[f64]| (0..3).map(|k| a[k] * b[k]).sum::<f64>();
    assert!((dot(&w[0], &w[0]) - 1.0).abs() < 1e-9 && (dot(&w[1], &w[1]) - 1.0).abs() < 1e-9);
    assert!(dot(&w[0], &w[1]).abs() < 1e-9 && w[0][3] == 0.0);
    let rep = gp.fit(x.as_ref(), &y).unwrap();
    assert!(
        rep.final_elbo > rep.initial_elbo,
        "{} -> {}",
        rep.initial_elbo,
        rep.final_elbo
    );
    let (m, v) = gp.predict_f(x.as_ref()).unwrap();
    assert!(v.iter().all(|&s| s >= 0.0) && m.iter().all(|s| s.is_finite()));
    let (m2, _) = gp.predict_f(x.as_ref()).unwrap();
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
    let back = DeepGp::from_json(&gp.to_json().unwrap()).unwrap();
    let (mb, vb) = back.predict_f(x.as_ref()).unwrap();
    for i in 0..n {
        assert!((m[i] - mb[i]).abs() < 1e-9 && (v[i] - vb[i]).abs() < 1e-9);
    }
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
