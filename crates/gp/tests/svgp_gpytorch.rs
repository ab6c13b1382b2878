//! The SVGP's ELBO, KL and predictions at fixed parameters against GPyTorch
//! (`ApproximateGP` + `CholeskyVariationalDistribution` + whitened `VariationalStrategy`,
//! `ConstantMean`, `ScaleKernel(RBFKernel(ard))`, `GaussianLikelihood`, float64).
//! Fixture: `crates/gp/tests/fixtures/svgp_gpytorch.json`, written by `tools/gp_svgp_fixture.py`.
//! GPyTorch's `VariationalELBO` is the ELBO divided by `num_data`; the fixture records both.

use faer::Mat;
use gprl_gp::kernels::KernelSpec;
use gprl_gp::mean::MeanSpec;
use gprl_gp::svgp::{Svgp, SvgpConfig};
use gprl_gp::GpModel;
use gprl_gp::{FullCovPrediction, Prediction};
use serde_json::Value;

fn mat(v: &Value) -> Mat<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn vecf(v: &Value) -> Vec<f64> {
    serde_json::from_value(v.clone()).unwrap()
}

fn close(what: &str, ours: f64, theirs: f64) {
    let tol = 1e-6 * theirs.abs().max(1.0);
    assert!(
        (ours - theirs).abs() <= tol,
        "{what}: ours {ours:.12} vs GPyTorch {theirs:.12}"
    );
}

#[test]
fn svgp_matches_gpytorch_at_fixed_parameters() {
    let fx: Value = serde_json::from_str(include_str!("fixtures/svgp_gpytorch.json")).unwrap();
    let x = mat(&fx["x"]);
    let y = vecf(&fx["y"]);
    let xt = mat(&fx["x_test"]);
    let z = mat(&fx["inducing"]);
    let n = fx["num_data"].as_u64().unwrap() as usize;
    let nb = fx["batch_size"].as_u64().unwrap() as usize;
    let spec = KernelSpec::Scale {
        variance: fx["outputscale"].as_f64().unwrap(),
        inner: Box::new(KernelSpec::SquaredExponential {
            lengthscales: vecf(&fx["lengthscales"]),
            variance: None,
        }),
    };
    let cfg = SvgpConfig {
        jitter: fx["jitter"].as_f64().unwrap(),
        ..SvgpConfig::default()
    };
    let mean = MeanSpec::Constant {
        value: fx["constant"].as_f64().unwrap(),
    }
    .build()
    .unwrap();
    let mut gp = Svgp::from_parts(
        &cfg,
        spec.build().unwrap(),
        z,
        mean,
        fx["noise"].as_f64().unwrap(),
    )
    .unwrap();
    gp.set_variational(&vecf(&fx["q_mu"]), mat(&fx["q_sqrt"]).as_ref())
        .unwrap();

    close("KL", gp.kl(), fx["kl"].as_f64().unwrap());
    let elbo = gp.elbo(x.as_ref(), &y, n).unwrap();
    close(
        "ELBO (full data, summed)",
        elbo,
        fx["elbo_full_sum"].as_f64().unwrap(),
    );
    close(
        "ELBO / N (GPyTorch's normalisation)",
        elbo / n as f64,
        fx["gpytorch_elbo_full"].as_f64().unwrap(),
    );
    let eb = gp.elbo(x.subrows(0, nb), &y[..nb], n).unwrap();
    close(
        "minibatch ELBO (scaled by N/B)",
        eb,
        fx["elbo_batch_sum"].as_f64().unwrap(),
    );

    let Prediction { mean: m, var: v } = gp.predict_f(xt.as_ref()).unwrap();
    let Prediction { var: vy, .. } = gp.predict_y(xt.as_ref()).unwrap();
    let (rm, rv, rvy) = (
        vecf(&fx["pred_f_mean"]),
        vecf(&fx["pred_f_var"]),
        vecf(&fx["pred_y_var"]),
    );
    for i in 0..xt.nrows() {
        close(&format!("mean[{i}]"), m[i], rm[i]);
        close(&format!("var_f[{i}]"), v[i], rv[i]);
        close(&format!("var_y[{i}]"), vy[i], rvy[i]);
    }
    // full covariance diagonal agrees with the marginal variances
    let FullCovPrediction { mean: mf, cov } = gp.predict_f_full_cov(xt.as_ref()).unwrap();
    for i in 0..xt.nrows() {
        close(&format!("full-cov mean[{i}]"), mf[i], rm[i]);
        close(&format!("full-cov diag[{i}]"), cov[(i, i)], rv[i]);
    }
}
