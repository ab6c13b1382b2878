//! Exact GP: finite-difference gradient of the NLL (noise fixed and free), closed forms of the
//! posterior, joint samples, save / load, errors on bad input, and a short fit.

use faer::Mat;
use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec, OptimizerKind};
use gprl_gp::kernels::KernelSpec;
use gprl_gp::likelihood::LikelihoodSpec;
use gprl_gp::mean::MeanSpec;
use gprl_gp::{FullCovPrediction, Prediction};
use gprl_gp::{GpError, GpModel};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn data(n: usize, d: usize) -> (Mat<f64>, Vec<f64>) {
    let x = Mat::from_fn(n, d, |i, j| {
        ((i * (j + 3)) as f64 * 0.618).fract() * 4.0 - 2.0
    });
    let y = (0..n)
        .map(|i| {
            (0..d).map(|j| (1.3 * x[(i, j)]).sin()).sum::<f64>() + 0.1 * ((i * 7) as f64).cos()
        })
        .collect();
    (x, y)
}

fn spec(kernel: KernelSpec, mean: MeanSpec, noise: f64, trainable: bool) -> ExactGpSpec {
    ExactGpSpec {
        kernel,
        mean,
        likelihood: LikelihoodSpec::Gaussian {
            variance: noise,
            lower_bound: 1e-6,
            trainable,
        },
    }
}

fn check_gradient(gp: &mut ExactGp) {
    let p = gp.params();
    let (f0, g) = gp.objective().unwrap();
    assert!((f0 - gp.neg_log_marginal_likelihood().unwrap()).abs() < 1e-10);
    let names = gp.param_names();
    let h = 1e-5;
    for i in 0..p.len() {
        let mut pp = p.clone();
        pp[i] += h;
        let fp = gp.objective_at(&pp).unwrap().0;
        pp[i] -= 2.0 * h;
        let fm = gp.objective_at(&pp).unwrap().0;
        let fd = (fp - fm) / (2.0 * h);
        let rel = (fd - g[i]).abs() / fd.abs().max(g[i].abs()).max(1e-2);
        assert!(
            rel < 1e-5,
            "{}: fd {fd} analytic {} rel {rel}",
            names[i],
            g[i]
        );
    }
    gp.set_params(&p).unwrap();
}

#[test]
fn nll_gradient_matches_finite_differences() {
    let (x, y) = data(30, 3);
    let kernels = [
        KernelSpec::scaled_se(3, 0.8, 1.5),
        KernelSpec::Matern52 {
            lengthscales: vec![0.7, 1.1, 1.9],
            variance: Some(0.9),
        },
        KernelSpec::Sum {
            kernels: vec![
                KernelSpec::Matern32 {
                    lengthscales: vec![1.0; 3],
                    variance: Some(1.0),
                },
                KernelSpec::Linear { variance: 0.2 },
            ],
        },
    ];
    let means = [
        MeanSpec::Zero,
        MeanSpec::Constant { value: 0.3 },
        MeanSpec::Linear {
            weights: vec![0.1, -0.2, 0.3],
            bias: 0.05,
        },
    ];
    for (k, m) in kernels.iter().zip(means.iter()) {
        for trainable in [true, false] {
            let mut gp =
                ExactGp::from_spec(x.as_ref(), &y, &spec(k.clone(), m.clone(), 0.05, trainable))
                    .unwrap();
            assert_eq!(gp.n_params(), gp.param_names().len());
            assert_eq!(
                gp.param_names().last().map(|s| s == "likelihood.variance"),
                Some(trainable)
            );
            check_gradient(&mut gp);
        }
    }
}

#[test]
fn nll_matches_dense_formula() {
    // −log N(y; 0, K + σ²I) by hand for N = 2, SE kernel, unit variance
    let x = Mat::from_fn(2, 1, |i, _| i as f64);
    let y = [0.5, -0.3];
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &spec(
            KernelSpec::SquaredExponential {
                lengthscales: vec![1.0],
                variance: None,
            },
            MeanSpec::Zero,
            0.1,
            true,
        ),
    )
    .unwrap();
    let k12 = (-0.5f64).exp();
    let (a, b, c) = (1.1, k12, 1.1);
    let det: f64 = a * c - b * b;
    let quad = (c * y[0] * y[0] - 2.0 * b * y[0] * y[1] + a * y[1] * y[1]) / det;
    let expect = 0.5 * quad + 0.5 * det.ln() + (2.0 * std::f64::consts::PI).ln();
    assert!((gp.neg_log_marginal_likelihood().unwrap() - expect).abs() < 1e-12);
}

#[test]
fn posterior_interpolates_with_tiny_noise_and_reverts_far_away() {
    let (x, y) = data(15, 2);
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &spec(
            KernelSpec::scaled_se(2, 0.7, 1.0),
            MeanSpec::Constant { value: 0.25 },
            1e-5,
            true,
        ),
    )
    .unwrap();
    let Prediction { mean: m, var: v } = gp.predict_f(x.as_ref()).unwrap();
    for i in 0..15 {
        assert!((m[i] - y[i]).abs() < 1e-3, "mean {i}: {} vs {}", m[i], y[i]);
        assert!(v[i] < 1e-4, "var {i}: {}", v[i]);
    }
    // far away: prior mean and prior variance
    let far = Mat::from_fn(1, 2, |_, _| 50.0);
    let Prediction { mean: m, var: v } = gp.predict_f(far.as_ref()).unwrap();
    assert!((m[0] - 0.25).abs() < 1e-9 && (v[0] - 1.0).abs() < 1e-9);
    let Prediction { var: vy, .. } = gp.predict_y(far.as_ref()).unwrap();
    assert!((vy[0] - v[0] - gp.likelihood().variance()).abs() < 1e-12);
    // full covariance agrees with the marginal variances
    let xs = Mat::from_fn(6, 2, |i, j| 0.3 * i as f64 - 0.2 * j as f64);
    let Prediction { mean: m1, var: v1 } = gp.predict_f(xs.as_ref()).unwrap();
    let FullCovPrediction { mean: m2, cov: c2 } = gp.predict_f_full_cov(xs.as_ref()).unwrap();
    for i in 0..6 {
        assert!((m1[i] - m2[i]).abs() < 1e-12);
        assert!((v1[i] - c2[(i, i)]).abs() < 1e-9);
    }
}

#[test]
fn joint_samples_have_the_predictive_covariance() {
    let (x, y) = data(12, 1);
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &spec(
            KernelSpec::scaled_se(1, 0.6, 1.0),
            MeanSpec::Zero,
            0.05,
            true,
        ),
    )
    .unwrap();
    let xs = Mat::from_fn(5, 1, |i, _| -2.5 + 1.2 * i as f64);
    let FullCovPrediction { mean, cov } = gp.predict_f_full_cov(xs.as_ref()).unwrap();
    let n = 20000;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let s = gp.sample_f(xs.as_ref(), n, &mut rng).unwrap();
    assert_eq!((s.nrows(), s.ncols()), (n, 5));
    let emp_mean: Vec<f64> = (0..5)
        .map(|j| (0..n).map(|i| s[(i, j)]).sum::<f64>() / n as f64)
        .collect();
    for a in 0..5 {
        assert!((emp_mean[a] - mean[a]).abs() < 4.0 * (cov[(a, a)] / n as f64).sqrt() + 1e-9);
        for b in 0..5 {
            let c = (0..n)
                .map(|i| (s[(i, a)] - emp_mean[a]) * (s[(i, b)] - emp_mean[b]))
                .sum::<f64>()
                / (n - 1) as f64;
            let scale = (cov[(a, a)] * cov[(b, b)]).sqrt();
            assert!(
                (c - cov[(a, b)]).abs() < 0.05 * scale + 1e-9,
                "cov[{a},{b}] {c} vs {}",
                cov[(a, b)]
            );
        }
    }
    // same seed, same draws
    let s2 = gp
        .sample_f(xs.as_ref(), 3, &mut ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    let s3 = gp
        .sample_f(xs.as_ref(), 3, &mut ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    assert_eq!(s2, s3);
}

#[test]
fn log_predictive_density_is_gaussian() {
    let (x, y) = data(10, 2);
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &spec(
            KernelSpec::scaled_se(2, 1.0, 1.0),
            MeanSpec::Zero,
            0.1,
            true,
        ),
    )
    .unwrap();
    let xs = Mat::from_fn(3, 2, |i, j| (i + j) as f64 * 0.4);
    let ys = [0.1, -0.2, 0.4];
    let Prediction { mean: m, var: v } = gp.predict_y(xs.as_ref()).unwrap();
    let expect: f64 = (0..3)
        .map(|i| {
            -0.5 * (2.0 * std::f64::consts::PI * v[i]).ln() - 0.5 * (ys[i] - m[i]).powi(2) / v[i]
        })
        .sum();
    assert!((gp.log_predictive_density(xs.as_ref(), &ys).unwrap() - expect).abs() < 1e-12);
    assert!(matches!(
        gp.log_predictive_density(xs.as_ref(), &ys[..2]),
        Err(GpError::ShapeMismatch { .. })
    ));
}

#[test]
fn fit_improves_and_save_load_round_trips() {
    let (x, y) = data(40, 2);
    let mut gp = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &ExactGpSpec::default_for_data(x.as_ref(), &y),
    )
    .unwrap();
    let before = gp.neg_log_marginal_likelihood().unwrap();
    let rep = gp
        .fit(&ExactGpConfig {
            iters: 100,
            ..Default::default()
        })
        .unwrap();
    assert!(
        rep.objective < before - 1.0,
        "{} vs {before}",
        rep.objective
    );
    assert!((rep.objective - gp.neg_log_marginal_likelihood().unwrap()).abs() < 1e-9);
    assert!(rep
        .hyperparameters
        .contains_key("kernel.inner.lengthscale[1]"));
    assert!(rep.hyperparameters.contains_key("likelihood.variance"));
    // Adam also decreases the objective
    let mut gp2 = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &ExactGpSpec::default_for_data(x.as_ref(), &y),
    )
    .unwrap();
    let rep2 = gp2
        .fit(&ExactGpConfig {
            optimizer: OptimizerKind::Adam,
            iters: 100,
            lr: 0.05,
            ..Default::default()
        })
        .unwrap();
    assert!(rep2.objective < before && rep2.objective >= rep.objective - 1e-6);
    // progress: one call per iteration, objectives as in the trace
    let mut gp4 = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &ExactGpSpec::default_for_data(x.as_ref(), &y),
    )
    .unwrap();
    let mut seen = Vec::new();
    let rep4 = gp4
        .fit_with_progress(
            &ExactGpConfig {
                iters: 15,
                ..Default::default()
            },
            &mut |run, it, v| seen.push((run, it, v)),
        )
        .unwrap();
    assert_eq!(seen.len(), rep4.iters);
    assert_eq!(seen.last().map(|s| s.2), rep4.trace.last().copied());
    // fixed noise stays fixed
    let mut gp3 = ExactGp::from_spec(
        x.as_ref(),
        &y,
        &ExactGpSpec::default_for_data(x.as_ref(), &y),
    )
    .unwrap();
    let s0 = gp3.likelihood().variance();
    gp3.fit(&ExactGpConfig {
        iters: 20,
        fix_noise: true,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(gp3.likelihood().variance(), s0);
    assert!(gp3.likelihood().trainable());
    // save / load: the same parameters and predictions, bit for bit
    let json = gp.to_json().unwrap();
    let back = ExactGp::from_json(&json).unwrap();
    assert_eq!(back.params(), gp.params());
    let xs = Mat::from_fn(4, 2, |i, j| 0.5 * i as f64 - j as f64);
    assert_eq!(
        gp.predict_y(xs.as_ref()).unwrap(),
        back.predict_y(xs.as_ref()).unwrap()
    );
    assert_eq!(
        gp.neg_log_marginal_likelihood().unwrap().to_bits(),
        back.neg_log_marginal_likelihood().unwrap().to_bits()
    );
    // a fixed noise round-trips too
    let mut fixed = gp.clone();
    fixed.set_noise_trainable(false);
    let fixed_back = ExactGp::from_json(&fixed.to_json().unwrap()).unwrap();
    assert_eq!(
        fixed_back.likelihood().variance().to_bits(),
        fixed.likelihood().variance().to_bits()
    );
    assert!(!fixed_back.likelihood().trainable());
    let path = std::env::temp_dir().join(format!("gprl_exact_{}.json", std::process::id()));
    gp.save(&path).unwrap();
    let loaded = ExactGp::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(loaded.params(), back.params());
    match ExactGp::load("/nonexistent/dir/model.json".as_ref()) {
        Err(GpError::Io(m)) => assert!(m.contains("/nonexistent/dir/model.json"), "{m}"),
        other => panic!("expected an Io error naming the file, got {other:?}"),
    }
    assert!(matches!(ExactGp::from_json("{"), Err(GpError::Serde(_))));
}

#[test]
fn bad_inputs_are_typed_errors() {
    let (x, y) = data(5, 2);
    let s = ExactGpSpec::scaled_se(2, 0.1);
    assert!(matches!(
        ExactGp::from_spec(x.as_ref(), &y[..4], &s),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(3, 0.1)),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut yn = y.clone();
    yn[2] = f64::NAN;
    assert!(matches!(
        ExactGp::from_spec(x.as_ref(), &yn, &s),
        Err(GpError::NonFinite { .. })
    ));
    let empty = Mat::<f64>::zeros(0, 2);
    assert!(matches!(
        ExactGp::from_spec(empty.as_ref(), &[], &s),
        Err(GpError::InvalidConfig { .. })
    ));
    let gp = ExactGp::from_spec(x.as_ref(), &y, &s).unwrap();
    let wrong = Mat::<f64>::zeros(3, 3);
    assert!(matches!(
        gp.predict_f(wrong.as_ref()),
        Err(GpError::ShapeMismatch { .. })
    ));
    let nan = Mat::from_fn(2, 2, |_, _| f64::NAN);
    assert!(matches!(
        gp.predict_f(nan.as_ref()),
        Err(GpError::NonFinite { .. })
    ));
    // sample_f and log_predictive_density check widths and lengths too
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert!(matches!(
        gp.sample_f(wrong.as_ref(), 2, &mut rng),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        gp.log_predictive_density(x.as_ref(), &y[..3]),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut gp = gp;
    assert!(matches!(
        gp.set_params(&[1.0]),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut p = gp.params();
    let before = p.clone();
    p[0] = f64::NAN;
    assert!(matches!(gp.set_params(&p), Err(GpError::NonFinite { .. })));
    assert_eq!(
        gp.params(),
        before,
        "a refused set_params leaves the model alone"
    );
    for bad in [f64::NAN, -1.0, 0.0] {
        assert!(matches!(
            gp.set_noise_variance(bad),
            Err(GpError::InvalidConfig { .. })
        ));
    }
    // the spec is checked on its own, and by from_spec
    let bad_spec = ExactGpSpec {
        kernel: KernelSpec::scaled_se(2, -1.0, 1.0),
        ..ExactGpSpec::scaled_se(2, 0.1)
    };
    assert!(matches!(
        bad_spec.validate(),
        Err(GpError::InvalidConfig { .. })
    ));
    assert!(ExactGpSpec::scaled_se(2, 0.1).validate().is_ok());
    assert!(ExactGp::from_spec(x.as_ref(), &y, &bad_spec).is_err());
    assert!(gp
        .fit(&ExactGpConfig {
            iters: 0,
            ..Default::default()
        })
        .is_err());
    // duplicated inputs with (almost) no noise: jitter rescues the factorisation
    let xd = Mat::from_fn(4, 1, |_, _| 1.0);
    let gpd = ExactGp::from_spec(
        xd.as_ref(),
        &[1.0, 1.0, 1.0, 1.0],
        &ExactGpSpec {
            kernel: KernelSpec::scaled_se(1, 1.0, 1.0),
            mean: MeanSpec::Zero,
            likelihood: LikelihoodSpec::Gaussian {
                variance: 1e-300,
                lower_bound: 0.0,
                trainable: true,
            },
        },
    )
    .unwrap();
    assert!(gpd.neg_log_marginal_likelihood().unwrap().is_finite());
}

#[test]
fn generic_loader_dispatches_on_the_model_tag() {
    let (x, y) = data(8, 2);
    let gp = ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(2, 0.1)).unwrap();
    let json = gp.to_json().unwrap();
    assert_eq!(gprl_gp::io::saved_model_kind(&json).unwrap(), "exact");
    let any = gprl_gp::io::model_from_json(&json).unwrap();
    assert_eq!(any.input_dim(), 2);
    let xs = Mat::from_fn(3, 2, |i, j| (i * j) as f64 * 0.3);
    assert_eq!(any.kind(), "exact");
    assert_eq!(
        any.predict_y(xs.as_ref()).unwrap(),
        gp.predict_y(xs.as_ref()).unwrap()
    );
    assert_eq!(any.hyperparameters(), gp.hyperparameters());
    assert!(matches!(
        gprl_gp::io::model_from_json(r#"{"model":"nope"}"#),
        Err(GpError::Serde(_))
    ));
    assert!(matches!(
        gprl_gp::io::model_from_json(r#"{"x":1}"#),
        Err(GpError::Serde(_))
    ));
}

#[test]
fn restarts_are_seeded_and_never_worse() {
    let (x, y) = data(25, 2);
    let s = ExactGpSpec::default_for_data(x.as_ref(), &y);
    let cfg = ExactGpConfig {
        iters: 30,
        restarts: 2,
        seed: 3,
        ..Default::default()
    };
    let mut a = ExactGp::from_spec(x.as_ref(), &y, &s).unwrap();
    let mut b = ExactGp::from_spec(x.as_ref(), &y, &s).unwrap();
    let ra = a.fit(&cfg).unwrap();
    let rb = b.fit(&cfg).unwrap();
    assert_eq!(ra.run_objectives.len(), 3);
    assert_eq!(ra.run_objectives, rb.run_objectives);
    assert_eq!(a.params(), b.params());
    let best = ra
        .run_objectives
        .iter()
        .cloned()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    assert!((ra.objective - best).abs() < 1e-9);
    // the report serialises (the CLI's --json line)
    let json = serde_json::to_string(&ra).unwrap();
    assert!(json.contains("\"optimizer\":\"lbfgs\"") && json.contains("\"objective\""));
}
