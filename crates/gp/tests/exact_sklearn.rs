//! Exact GP against scikit-learn's GaussianProcessRegressor on the diabetes data (standardised).
//!
//! Fixture: crates/gp/tests/fixtures/exact_diabetes.json, made by tools/gp_exact_fixture.py
//! (ConstantKernel * RBF(ARD) + WhiteKernel, alpha = 0, n_restarts_optimizer = 8). The same
//! model here is Scale(SquaredExponential ARD), zero mean, Gaussian noise.

use faer::Mat;
use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec};
use gprl_gp::kernels::KernelSpec;
use gprl_gp::likelihood::LikelihoodSpec;
use gprl_gp::mean::MeanSpec;
use gprl_gp::GpModel;
use gprl_gp::Prediction;
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    constant_value: f64,
    lengthscales: Vec<f64>,
    noise_level: f64,
    log_marginal_likelihood: f64,
    log_marginal_likelihood_at_ones: f64,
    x: Vec<Vec<f64>>,
    y: Vec<f64>,
    x_test: Vec<Vec<f64>>,
    pred_mean: Vec<f64>,
    pred_std: Vec<f64>,
}

fn load() -> (Fixture, Mat<f64>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/exact_diabetes.json"
    );
    let f: Fixture = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let x = Mat::from_fn(f.x.len(), f.x[0].len(), |i, j| f.x[i][j]);
    (f, x)
}

fn spec(constant: f64, lengthscales: Vec<f64>, noise: f64) -> ExactGpSpec {
    ExactGpSpec {
        kernel: KernelSpec::Scale {
            variance: constant,
            inner: Box::new(KernelSpec::SquaredExponential {
                lengthscales,
                variance: None,
            }),
        },
        mean: MeanSpec::Zero,
        likelihood: LikelihoodSpec::Gaussian {
            variance: noise,
            lower_bound: 1e-6,
            trainable: true,
        },
    }
}

#[test]
fn mll_equals_sklearn_at_its_hyperparameters() {
    let (f, x) = load();
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &f.y,
        &spec(f.constant_value, f.lengthscales.clone(), f.noise_level),
    )
    .unwrap();
    let ours = gp.log_marginal_likelihood().unwrap();
    let rel = (ours - f.log_marginal_likelihood).abs() / f.log_marginal_likelihood.abs();
    assert!(
        rel < 1e-6,
        "ours {ours} sklearn {} rel {rel}",
        f.log_marginal_likelihood
    );
    let gp1 = ExactGp::from_spec(x.as_ref(), &f.y, &spec(1.0, vec![1.0; 10], 1.0)).unwrap();
    let ours1 = gp1.log_marginal_likelihood().unwrap();
    let rel1 =
        (ours1 - f.log_marginal_likelihood_at_ones).abs() / f.log_marginal_likelihood_at_ones.abs();
    assert!(
        rel1 < 1e-6,
        "at ones: ours {ours1} sklearn {}",
        f.log_marginal_likelihood_at_ones
    );
}

#[test]
fn optimised_mll_within_half_a_percent_of_sklearn() {
    let (f, x) = load();
    // a sensible start for standardised inputs: lengthscales √D, unit signal, noise 0.5
    let init = spec(1.0, vec![(10f64).sqrt(); 10], 0.5);
    let mut gp = ExactGp::from_spec(x.as_ref(), &f.y, &init).unwrap();
    let rep = gp
        .fit(&ExactGpConfig {
            iters: 300,
            ..Default::default()
        })
        .unwrap();
    let ours = -rep.objective;
    let rel = (ours - f.log_marginal_likelihood).abs() / f.log_marginal_likelihood.abs();
    eprintln!(
        "ours {ours:.4} sklearn {:.4} rel {rel:.2e} ({} iters, {} evals, {})",
        f.log_marginal_likelihood, rep.iters, rep.n_evals, rep.message
    );
    assert!(
        rel < 5e-3,
        "ours {ours} sklearn {}",
        f.log_marginal_likelihood
    );
    let noise = rep.hyperparameters["likelihood.variance"];
    assert!(
        (noise - f.noise_level).abs() < 0.05,
        "noise {noise} vs {}",
        f.noise_level
    );
}

#[test]
fn predictions_equal_sklearn_at_its_hyperparameters() {
    let (f, x) = load();
    let gp = ExactGp::from_spec(
        x.as_ref(),
        &f.y,
        &spec(f.constant_value, f.lengthscales.clone(), f.noise_level),
    )
    .unwrap();
    let xt = Mat::from_fn(f.x_test.len(), f.x_test[0].len(), |i, j| f.x_test[i][j]);
    let Prediction { mean: m, var: v } = gp.predict_y(xt.as_ref()).unwrap();
    for i in 0..m.len() {
        assert!(
            (m[i] - f.pred_mean[i]).abs() < 1e-6 * (1.0 + f.pred_mean[i].abs()),
            "mean {i}: {} vs {}",
            m[i],
            f.pred_mean[i]
        );
        let sd = v[i].sqrt();
        assert!(
            (sd - f.pred_std[i]).abs() < 1e-6 * f.pred_std[i],
            "std {i}: {sd} vs {}",
            f.pred_std[i]
        );
    }
}
