//! Method equivalence (GPflow's `test_method_equivalence` idea): an SVGP whose inducing inputs
//! are the training inputs, with the optimal Gaussian q(u) for the Gaussian likelihood
//! (Titsias 2009) and no jitter, is the exact GP: the ELBO equals the exact log marginal
//! likelihood and the predictive mean / variance equal the exact posterior's, to 1e-6.

use faer::Mat;
use gprl_gp::exact::ExactGp;
use gprl_gp::kernels::KernelSpec;
use gprl_gp::likelihood::Gaussian;
use gprl_gp::mean::MeanSpec;
use gprl_gp::svgp::{Svgp, SvgpConfig};
use gprl_gp::GpModel;
use gprl_gp::{FullCovPrediction, Prediction};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn svgp_with_z_eq_x_and_optimal_q_is_the_exact_gp() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (n, d) = (25, 2);
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| rng.random_range(-3.0..3.0));
    let y: Vec<f64> = (0..n)
        .map(|i| x[(i, 0)].sin() * 1.5 + 0.3 * x[(i, 1)] + 0.1 * rng.random_range(-1.0f64..1.0))
        .collect();
    let xt: Mat<f64> = Mat::from_fn(12, d, |_, _| rng.random_range(-3.5..3.5));
    let spec = KernelSpec::Scale {
        variance: 1.5,
        inner: Box::new(KernelSpec::SquaredExponential {
            lengthscales: vec![1.1, 1.7],
            variance: None,
        }),
    };
    let noise = 0.1;
    let mean = MeanSpec::Constant { value: 0.2 };

    let exact = ExactGp::new(
        x.as_ref(),
        &y,
        spec.build().unwrap(),
        mean.build().unwrap(),
        Gaussian::new(noise).unwrap(),
    )
    .unwrap();
    let lml = exact.log_marginal_likelihood().unwrap();

    let cfg = SvgpConfig {
        jitter: 0.0,
        ..SvgpConfig::default()
    };
    let mut gp = Svgp::from_parts(
        &cfg,
        spec.build().unwrap(),
        x.clone(),
        mean.build().unwrap(),
        noise,
    )
    .unwrap();
    gp.set_optimal_variational(x.as_ref(), &y).unwrap();
    let elbo = gp.elbo(x.as_ref(), &y, n).unwrap();
    assert!(
        (elbo - lml).abs() < 1e-6 * lml.abs().max(1.0),
        "ELBO {elbo:.12} vs exact log marginal likelihood {lml:.12}"
    );

    // any other q(u) gives a smaller ELBO (it is a lower bound)
    let mut worse = gp.clone();
    let m: Vec<f64> = gp.unit().q_mu().iter().map(|v| v + 0.05).collect();
    worse.set_variational(&m, gp.unit().q_sqrt()).unwrap();
    assert!(worse.elbo(x.as_ref(), &y, n).unwrap() < elbo);

    let Prediction { mean: ms, var: vs } = gp.predict_f(xt.as_ref()).unwrap();
    let Prediction { mean: me, var: ve } = exact.predict_f(xt.as_ref()).unwrap();
    for i in 0..xt.nrows() {
        assert!(
            (ms[i] - me[i]).abs() < 1e-6,
            "mean[{i}]: {} vs {}",
            ms[i],
            me[i]
        );
        assert!(
            (vs[i] - ve[i]).abs() < 1e-6,
            "var[{i}]: {} vs {}",
            vs[i],
            ve[i]
        );
    }
    let FullCovPrediction { cov: cs, .. } = gp.predict_f_full_cov(xt.as_ref()).unwrap();
    let FullCovPrediction { cov: ce, .. } = exact.predict_f_full_cov(xt.as_ref()).unwrap();
    for j in 0..xt.nrows() {
        for i in 0..xt.nrows() {
            assert!((cs[(i, j)] - ce[(i, j)]).abs() < 1e-6, "cov[{i},{j}]");
        }
    }
}
