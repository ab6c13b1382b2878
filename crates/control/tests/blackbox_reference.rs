//! Replay of the CoRL 2022 reference code's own black-box runs (fixture
//! `fixtures/mcppi_ref_replay.json`, written by `tools/mcppi_ref/make_replay_fixture.py` from
//! JoeMWatson/monte-carlo-posterior-policy-iteration@f25595fe, seed 0, d = 5, K = 100, start
//! N(1, 0.5 I)). Each snapshot holds the reference's policy before an update, the K samples it
//! drew (as offsets from its mean), and the temperature, ESS and policy after its update. Here the same samples are costed
//! with our test functions, weighted with our rules (reference hyperparameters) and refitted with
//! our M-step: the result must be the reference's. This checks the E- and M-steps on the
//! reference's actual trajectory, independently of the random streams (the reference draws with
//! NumPy's MT19937 + SVD-based `multivariate_normal`, we with ChaCha8 + Cholesky).

use faer::Mat;
use gprl_control::blackbox::{Objective, OptimizeConfig, TestFunction, REFERENCE_ALPHA};
use gprl_control::priors::Gaussian;
use gprl_control::Method;
use serde::Deserialize;

#[derive(Deserialize)]
struct Snapshot {
    iteration: usize,
    mu_before: Vec<f64>,
    sigma_before: Vec<Vec<f64>>,
    deltas: Vec<Vec<f64>>,
    ess: f64,
    mu_after: Vec<f64>,
    sigma_after: Vec<Vec<f64>>,
    alpha: Option<f64>,
    alpha_bounded: Option<f64>,
}

#[derive(Deserialize)]
struct Run {
    function: String,
    method: String,
    snapshots: Vec<Snapshot>,
}

#[derive(Deserialize)]
struct Fixture {
    runs: Vec<Run>,
}

fn mat(rows: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows.len(), |i, j| rows[i][j])
}

fn method(name: &str) -> Method {
    match name {
        "Cem" => Method::Cem,
        "Reps" => Method::Reps,
        "Lbps" => Method::Lbps,
        "Essps" => Method::Essps,
        "Mppi" => Method::Mppi,
        "Ais" => Method::Ais,
        other => panic!("fixture method {other}"),
    }
}

fn function(name: &str) -> TestFunction {
    match name {
        "Rosenbrock" => TestFunction::Rosenbrock,
        "Rastrigin" => TestFunction::Rastrigin,
        other => panic!("fixture function {other}"),
    }
}

/// Largest |a − b| relative to the largest |b| of the snapshot.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn our_updates_reproduce_the_reference_updates_on_its_own_samples() {
    let fx: Fixture = serde_json::from_str(include_str!("fixtures/mcppi_ref_replay.json")).unwrap();
    let mut checked = 0;
    for run in &fx.runs {
        let f = function(&run.function);
        let m = method(&run.method);
        let mut cfg = OptimizeConfig::new(f, m, 0).method;
        // the reference's runner gives AIS (like MPPI) its `--alpha` default 0.9
        cfg.ais_alpha = REFERENCE_ALPHA;
        let obj = Objective::new(f, 5);
        for s in &run.snapshots {
            let tag = format!("{} {} it {}", run.function, run.method, s.iteration);
            let n = s.mu_before.len();
            // the reference's samples, stored as offsets from its mean (one IEEE addition)
            let samples: Vec<Vec<f64>> = s
                .deltas
                .iter()
                .map(|d| d.iter().zip(&s.mu_before).map(|(d, m)| m + d).collect())
                .collect();
            let flat: Vec<f64> = samples.iter().flatten().copied().collect();
            let costs: Vec<f64> = samples.iter().map(|x| obj.value(x)).collect();
            let w = cfg.rule().weigh(&costs);
            // temperature: REPS's dual is solved by L-BFGS-B in the reference (tolerance-limited);
            // LBPS / ESSPS by unbounded Brent, which must agree with our bounded search whenever
            // the fixture's bounded answer does
            if let (Some(ours), Some(theirs)) = (w.alpha, s.alpha) {
                let target = s.alpha_bounded.unwrap_or(theirs);
                let tol = if m == Method::Reps { 2e-3 } else { 1e-5 };
                assert!(
                    ((ours - target) / target).abs() < tol,
                    "{tag}: alpha {ours} vs reference {theirs} (bounded {target})"
                );
            }
            assert!(
                ((w.ess - s.ess) / s.ess).abs() < 1e-3,
                "{tag}: ess {} vs {}",
                w.ess,
                s.ess
            );
            let mut g =
                Gaussian::new(s.mu_before.clone(), mat(&s.sigma_before), m == Method::Cem).unwrap();
            g.m_step(&flat, &w.w, cfg.updates_covariance());
            // no search (CEM, MPPI, AIS): the same numbers up to rounding. LBPS / ESSPS: the
            // temperatures agree to 1e-8..1e-6 (Brent's tolerance on a flat or kinked objective),
            // REPS to ~1e-4 (L-BFGS-B's), which moves the weights, hence the moments, about as much.
            let tol = match m {
                Method::Cem | Method::Mppi | Method::Ais => 1e-12,
                Method::Reps => 1e-4,
                _ => 1e-5,
            };
            let dm = rel_diff(&g.mean, &s.mu_after);
            assert!(dm < tol, "{tag}: mean off by {dm:e} (rel)");
            let ours: Vec<f64> = (0..n * n).map(|k| g.cov[(k / n, k % n)]).collect();
            let theirs: Vec<f64> = s.sigma_after.iter().flatten().copied().collect();
            let dc = rel_diff(&ours, &theirs);
            eprintln!(
                "{tag}: alpha {:?} vs {:?}, ess {:.6} vs {:.6}, mean {dm:.1e}, cov {dc:.1e}",
                w.alpha, s.alpha, w.ess, s.ess
            );
            assert!(dc < tol, "{tag}: covariance off by {dc:e} (rel)");
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} snapshots");
}
