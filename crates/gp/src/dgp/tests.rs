//! Unit tests of the deep GP that need its private state (the forward pass, the config field).

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::forward::{Hidden, Kzz};
use super::*;
use crate::error::GpError;
use crate::model::{sample_mvn, GpModel};
use crate::svgp::{InducingInit, UnitCache};

fn toy(num_samples: usize, train_samples: Option<usize>) -> (DeepGp, Mat<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 40;
    let x: Mat<f64> = Mat::from_fn(n, 3, |_, _| rng.random_range(-2.0..2.0));
    let y: Vec<f64> = (0..n).map(|i| x[(i, 0)].sin() + 0.2 * x[(i, 1)]).collect();
    let cfg = DeepGpConfig {
        num_layers: 3,
        hidden_units: 2,
        num_inducing: 8,
        num_samples,
        train_samples,
        hidden_q_sqrt_init: 0.2,
        inducing_init: InducingInit::RandomSubset,
        ..DeepGpConfig::default()
    };
    let gp = DeepGp::new(&cfg, x.as_ref(), &y).unwrap();
    (gp, x, y)
}

/// The factored prediction and joint-draw paths give the numbers of a pass that factors
/// every unit afresh (the pre-factoring code path).
#[test]
fn factored_paths_equal_fresh_factorisations() {
    let (mut gp, x, y) = toy(3, None);
    gp.step(x.as_ref(), &y, 40).unwrap();
    let mut f = gp.factor().unwrap();
    let samples = gp.predict_samples_with(&mut f, x.as_ref()).unwrap();
    let mut pass = Pass::default();
    let mut rng = ChaCha8Rng::seed_from_u64(gp.config.seed.wrapping_add(0x9e37));
    gp.forward(
        x.as_ref(),
        3,
        &mut pass,
        &mut rng,
        Kzz::Factor,
        Hidden::Sample,
    )
    .unwrap();
    let fc = &pass.caches[2][0];
    assert_eq!(samples.len(), 3);
    for (k, p) in samples.iter().enumerate() {
        for r in 0..40 {
            assert_eq!(p.mean[r], fc.mean[k * 40 + r]);
            assert_eq!(p.var[r], fc.var[k * 40 + r].max(0.0));
        }
    }
    // joint draw: fresh unit forwards, full covariances and draws layer by layer
    let xs = x.subrows(0, 4);
    let mut r1 = ChaCha8Rng::seed_from_u64(9);
    let mut r2 = r1.clone();
    let got = gp.sample_joint_with(&mut f, xs, &mut r1).unwrap();
    let mut input = xs.to_owned();
    for units in &gp.layers()[..2] {
        let mut next = Mat::<f64>::zeros(4, units.len());
        for (j, u) in units.iter().enumerate() {
            let mut c = UnitCache::default();
            u.forward(input.as_ref(), &mut c).unwrap();
            let cov = u.full_cov(input.as_ref(), &c).unwrap();
            let d = sample_mvn(&c.mean, cov.as_ref(), 1, &mut r2).unwrap();
            for i in 0..4 {
                next[(i, j)] = d[(0, i)];
            }
        }
        input = next;
    }
    let u = &gp.layers()[2][0];
    let mut c = UnitCache::default();
    u.forward(input.as_ref(), &mut c).unwrap();
    let cov = u.full_cov(input.as_ref(), &c).unwrap();
    let d = sample_mvn(&c.mean, cov.as_ref(), 1, &mut r2).unwrap();
    for i in 0..4 {
        assert_eq!(got[i], d[(0, i)]);
    }
    // a parameter change makes the factors stale
    gp.step(x.as_ref(), &y, 40).unwrap();
    assert!(matches!(
        gp.predict_f_with(&mut f, x.as_ref()),
        Err(GpError::InvalidConfig { .. })
    ));
}

/// Mean propagation: the output layer's moments with every hidden layer fed its
/// predecessor's mean, i.e. the last layer of [`DeepGp::predict_layers`]; deterministic, and
/// it leaves joint draws alone.
#[test]
fn mean_propagation_feeds_the_hidden_means() {
    let (mut gp, x, y) = toy(4, Some(1));
    for _ in 0..5 {
        gp.step(x.as_ref(), &y, 40).unwrap();
    }
    let mc_mean = gp.predict_f(x.as_ref()).unwrap().mean;
    let mut r1 = ChaCha8Rng::seed_from_u64(3);
    let draw_mc = gp.sample_joint_once(x.subrows(0, 3), &mut r1).unwrap();
    gp.config.prediction = DgpPrediction::MeanPropagation;
    let crate::model::Prediction { mean, var } = gp.predict_f(x.as_ref()).unwrap();
    let layers = gp.predict_layers(x.as_ref()).unwrap();
    let (lm, lv) = (&layers[2][0].mean, &layers[2][0].var);
    for i in 0..40 {
        assert!(
            (mean[i] - lm[i]).abs() <= 1e-12 * (1.0 + lm[i].abs()),
            "{i}"
        );
        assert!((var[i] - lv[i]).abs() <= 1e-12 * (1.0 + lv[i].abs()), "{i}");
    }
    // not the Monte Carlo mixture (the hidden layers are not deterministic here)
    assert!(mean.iter().zip(&mc_mean).any(|(a, b)| (a - b).abs() > 1e-6));
    assert_eq!(gp.predict_f(x.as_ref()).unwrap().mean, mean);
    let mut r2 = ChaCha8Rng::seed_from_u64(3);
    assert_eq!(
        gp.sample_joint_once(x.subrows(0, 3), &mut r2).unwrap(),
        draw_mc
    );
}

/// `train_samples` sets the ELBO's S (and only it); 0 is refused.
#[test]
fn train_samples_sets_the_elbo_sample_count() {
    let (a, x, y) = toy(5, Some(1));
    let (b, _, _) = toy(1, None);
    assert_eq!(
        a.elbo_seeded(x.as_ref(), &y, 40, 7).unwrap(),
        b.elbo_seeded(x.as_ref(), &y, 40, 7).unwrap()
    );
    let pa = a.predict_samples(x.as_ref()).unwrap();
    assert_eq!(pa.len(), 5);
    let bad = DeepGpConfig {
        train_samples: Some(0),
        ..DeepGpConfig::default()
    };
    assert!(matches!(bad.validate(), Err(GpError::InvalidConfig { .. })));
    for v in [0.0, -1.0, f64::NAN] {
        let bad = DeepGpConfig {
            output_kernel_variance: Some(v),
            ..DeepGpConfig::default()
        };
        assert!(matches!(bad.validate(), Err(GpError::InvalidConfig { .. })));
    }
}

/// `elbo(&self)` is repeatable and leaves the model (its RNG included) alone, so training after
/// it takes the same steps as training without it.
#[test]
fn elbo_is_a_pure_function_of_the_model() {
    let (mut a, x, y) = toy(3, None);
    let (mut b, _, _) = toy(3, None);
    let e1 = a.elbo(x.as_ref(), &y, 40).unwrap();
    assert_eq!(e1, a.elbo(x.as_ref(), &y, 40).unwrap());
    for _ in 0..3 {
        a.step(x.as_ref(), &y, 40).unwrap();
        b.step(x.as_ref(), &y, 40).unwrap();
    }
    assert_eq!(a.params(), b.params());
    assert!(matches!(
        a.elbo(x.as_ref(), &y[..5], 40),
        Err(GpError::ShapeMismatch { .. })
    ));
}
