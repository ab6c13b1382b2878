//! Black-box suite at the reference setting (d = 5, K = 100, 50 iterations, start N(1, 0.5 I),
//! seeds 0..5, median final cost f(μ) − f*). The targets are < 0.05 on Rosenbrock and
//! < 5 on Rastrigin (the CoRL 2022 code reaches 0.013–0.034 and 3.0–4.1 on *its* seeds 0–4).
//! Measured here: ESSPS 0.0056 / 4.97 and REPS with ε = 1 0.018 / 2.98 meet both; LBPS (δ = 0.5)
//! and CEM (10 elites, diagonal) meet Rastrigin, and on Rosenbrock reach 0.19 and 0.34, so their
//! Rosenbrock check below is the looser < 0.5.
//!
//! Why the gap to the reference's 5-seed figures is not a porting error: `blackbox_reference.rs`
//! replays the reference's own iterations (our updates on its samples land on its updates), and
//! over seeds 0–99 the reference code itself has medians 0.286 (CEM), 0.098 (REPS), 0.064 (LBPS),
//! 0.018 (ESSPS) on Rosenbrock against our 0.335, 0.120, 0.065, 0.0067 (Mann–Whitney p ≥ 0.36);
//! only 5 % of its 5-seed blocks give CEM a median below 0.05 (the reference code,
//! JoeMWatson/monte-carlo-posterior-policy-iteration, run over those seeds with
//! `tools/mcppi_ref/`).

use gprl_control::blackbox::{optimize, Objective, OptimizeConfig, TestFunction};
use gprl_control::{ControlError, Method};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn median_final(f: TestFunction, m: Method, eps: Option<f64>) -> f64 {
    median(
        (0..5)
            .map(|s| {
                let mut c = OptimizeConfig::new(f, m, s);
                if let Some(e) = eps {
                    c.method.reps_epsilon = e;
                }
                optimize(&c).unwrap().final_cost
            })
            .collect(),
    )
}

#[test]
fn rosenbrock_and_rastrigin_medians() {
    for (m, eps, ros_max) in [
        (Method::Essps, None, 0.05),
        (Method::Reps, Some(1.0), 0.05),
        (Method::Lbps, None, 0.5),
        (Method::Cem, None, 0.5),
    ] {
        let ros = median_final(TestFunction::Rosenbrock, m, eps);
        let ras = median_final(TestFunction::Rastrigin, m, eps);
        eprintln!("{m}: rosenbrock {ros:.4}, rastrigin {ras:.3}");
        assert!(ros < ros_max, "{m} rosenbrock median {ros}");
        assert!(ras < 5.0, "{m} rastrigin median {ras}");
    }
}

#[test]
fn every_method_improves_on_the_far_starts() {
    for f in TestFunction::ALL {
        let start = Objective::new(f, 5).value(&[1.0; 5]);
        for m in Method::ALL {
            let mut cfg = OptimizeConfig::new(f, m, 1);
            cfg.iters = 30;
            let r = optimize(&cfg).unwrap();
            assert!(r.final_cost.is_finite());
            assert_eq!(r.trace.len(), 30);
            assert_eq!(r.cost_trace.len(), 30);
            if start > 10.0 {
                assert!(
                    r.final_cost < 0.5 * start,
                    "{f:?} {m}: {} vs start {start}",
                    r.final_cost
                );
            }
        }
    }
}

#[test]
fn same_seed_same_numbers() {
    let cfg = OptimizeConfig::new(TestFunction::NoisySphere, Method::Lbps, 7);
    let a = optimize(&cfg).unwrap();
    let b = optimize(&cfg).unwrap();
    assert_eq!(a.final_mean, b.final_mean);
    assert_eq!(a.trace, b.trace);
}

#[test]
fn bad_configs_are_typed_errors() {
    let mut cfg = OptimizeConfig::new(TestFunction::Rosenbrock, Method::Cem, 0);
    cfg.samples = 5;
    assert!(matches!(
        optimize(&cfg),
        Err(ControlError::TooFewSamples {
            samples: 5,
            elites: 10
        })
    ));
    let mut cfg = OptimizeConfig::new(TestFunction::Rosenbrock, Method::Lbps, 0);
    cfg.method.lbps_delta = 1.5;
    assert!(matches!(
        optimize(&cfg),
        Err(ControlError::InvalidConfig {
            field: "lbps_delta",
            ..
        })
    ));
    let mut cfg = OptimizeConfig::new(TestFunction::Himmelblau, Method::Reps, 0);
    cfg.dim = 1;
    assert!(matches!(
        optimize(&cfg),
        Err(ControlError::InvalidConfig { field: "dim", .. })
    ));
    assert!(matches!(
        "cma".parse::<Method>(),
        Err(ControlError::UnknownMethod { .. })
    ));
}
