//! The thesis' step-function experiment (appendix B.5): the 4-layer deep GP fits the
//! discontinuity at x = 0.5 and beats the SVGP in test RMSE (the test inputs lie outside the
//! training range, on both sides of it).

use gprl_experiments::step_function::{
    step, step_function, step_function_data, StepFunctionConfig,
};

#[test]
fn data_is_as_described_and_seeded() {
    let cfg = StepFunctionConfig::default();
    let (tr, te) = step_function_data(&cfg).unwrap();
    assert_eq!((tr.x.len(), te.x.len()), (150, 50));
    assert!(tr.x.iter().all(|&x| (0.0..=1.0).contains(&x)));
    assert!(te
        .x
        .iter()
        .all(|&x| (-0.2..0.0).contains(&x) || (x > 1.0 && x <= 1.2)));
    assert_eq!(te.x.iter().filter(|&&x| x < 0.0).count(), 25);
    let (tr2, _) = step_function_data(&cfg).unwrap();
    assert_eq!(tr, tr2);
}

#[test]
fn deep_gp_fits_the_step_and_beats_the_svgp() {
    // fewer inducing points and samples than the thesis defaults keep the test at a few seconds
    let cfg = StepFunctionConfig {
        exact_gp: false,
        num_inducing: 30,
        dgp_samples: 5,
        ..StepFunctionConfig::default()
    };
    let r = step_function(&cfg).unwrap();
    let svgp = r.model("svgp").unwrap();
    let dgp = r.model("dgp").unwrap();
    eprintln!(
        "test RMSE: svgp {:.4}, dgp {:.4}; train RMSE: svgp {:.4}, dgp {:.4}; fit s: {:.2} {:.2}",
        svgp.test_rmse,
        dgp.test_rmse,
        svgp.train_rmse,
        dgp.train_rmse,
        svgp.fit_seconds,
        dgp.fit_seconds
    );
    assert!(
        dgp.test_rmse < svgp.test_rmse,
        "dgp {} vs svgp {}",
        dgp.test_rmse,
        svgp.test_rmse
    );
    // near the jump: on [0.4, 0.47] and [0.53, 0.6] the deep GP's mean is on the right side
    // and within 0.3 of the step
    let mut worst: f64 = 0.0;
    for (i, &g) in r.grid.iter().enumerate() {
        if (0.4..=0.47).contains(&g) || (0.53..=0.6).contains(&g) {
            worst = worst.max((dgp.mean[i] - step(g)).abs());
        }
    }
    assert!(worst < 0.3, "deep GP error near the jump {worst}");
    assert_eq!(r.dgp_layers.len(), 4);
}
