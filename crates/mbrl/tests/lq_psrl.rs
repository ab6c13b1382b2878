//! Linear-quadratic PSRL: the Riccati solver against the scalar closed form, and sublinear
//! regret (log-log slope of the mean cumulative regret over 10 seeds below 0.75).

use gprl_mbrl::lq::{
    dare, log_log_slope, run_lq_psrl, scalar_riccati, EpisodeSchedule, LqPsrlConfig, LqSystem,
};
use gprl_mbrl::MbrlError;

fn double_integrator() -> LqSystem {
    LqSystem {
        n: 2,
        m: 1,
        a: vec![1.0, 0.2, 0.0, 1.0],
        b: vec![0.0, 0.2],
        q: vec![1.0, 0.0, 0.0, 0.1],
        r: vec![0.1],
        noise_var: 0.01,
    }
}

#[test]
fn riccati_matches_the_scalar_closed_form() {
    for (a, b, q, r) in [
        (1.2, 0.5, 1.0, 0.3),
        (0.9, 1.0, 2.0, 1.0),
        (1.0, 0.1, 1.0, 0.01),
    ] {
        let sys = LqSystem {
            n: 1,
            m: 1,
            a: vec![a],
            b: vec![b],
            q: vec![q],
            r: vec![r],
            noise_var: 0.5,
        };
        let ric = sys.lqr().unwrap();
        let p = scalar_riccati(a, b, q, r);
        assert!((ric.p[0] - p).abs() < 1e-8 * p, "{} vs {p}", ric.p[0]);
        let k = b * p * a / (r + b * b * p);
        assert!((ric.k[0] - k).abs() < 1e-8 * k.abs().max(1.0));
        // J* = σ² P, and the closed loop's Lyapunov cost of K* agrees.
        let j = sys.optimal_cost().unwrap();
        assert!((j - 0.5 * p).abs() < 1e-8 * p);
        assert!((sys.gain_cost(&ric.k).unwrap() - j).abs() < 1e-6 * j);
        // A worse gain costs more.
        assert!(sys.gain_cost(&[k * 0.8]).unwrap() > j);
    }
    // The matrix case satisfies the Riccati equation.
    let sys = double_integrator();
    let ric = dare(&sys, 1e-13, 100_000).unwrap();
    let j = sys.optimal_cost().unwrap();
    assert!((sys.gain_cost(&ric.k).unwrap() - j).abs() < 1e-6 * j);
    // An unstabilisable pair (unstable mode the input cannot reach) has no solution.
    let bad = LqSystem {
        a: vec![1.5, 0.0, 0.0, 1.0],
        b: vec![0.0, 1.0],
        ..sys
    };
    assert!(matches!(
        dare(&bad, 1e-12, 10_000),
        Err(MbrlError::NoConvergence { .. })
    ));
}

#[test]
fn lq_psrl_regret_is_sublinear() {
    let sys = double_integrator();
    let (steps, seeds) = (3000, 10);
    // 50 steps of white-noise excitation first (`warmup_steps`), then Thompson sampling every 10
    // steps.
    let mut mean = vec![0.0; steps];
    let mut failed = 0;
    for seed in 0..seeds {
        let mut cfg = LqPsrlConfig::new(steps, EpisodeSchedule::Fixed { len: 10 }, seed);
        cfg.x0 = Some(vec![1.0, 0.0]);
        cfg.warmup_steps = 50;
        let run = run_lq_psrl(&sys, &cfg).unwrap();
        assert_eq!(run.cumulative_regret.len(), steps);
        assert_eq!(run.realised_regret.len(), steps);
        failed += run.failed_samples;
        for (m, r) in mean.iter_mut().zip(&run.cumulative_regret) {
            *m += r / seeds as f64;
        }
    }
    // The warm-up's regret (open-loop excitation) is a constant offset that would flatten the
    // slope by itself: fit the regret accrued after it, against the steps since it ended.
    let warm = 50;
    let post: Vec<f64> = mean.iter().map(|r| r - mean[warm - 1]).collect();
    let t: Vec<f64> = (steps / 10..steps).map(|i| (i + 1 - warm) as f64).collect();
    let s = log_log_slope(&t, &post[steps / 10..]);
    eprintln!(
        "LQ PSRL: slope {s:.3}; regret of the warm-up {:.3}, after it: at T/10 {:.4}, T/2 {:.4}, \
         T {:.4}; failed draws {failed}",
        mean[warm - 1],
        post[steps / 10 - 1],
        post[steps / 2 - 1],
        post[steps - 1]
    );
    assert!(s < 0.75, "slope {s}");
    assert!(post[steps - 1] > 0.0);
    // Decelerating: the second half adds less than the first.
    assert!(post[steps - 1] - post[steps / 2 - 1] < post[steps / 2 - 1]);
}

#[test]
fn tsde_schedule_runs_and_bad_configs_are_typed_errors() {
    let sys = double_integrator();
    let cfg = LqPsrlConfig::new(500, EpisodeSchedule::Tsde, 3);
    let run = run_lq_psrl(&sys, &cfg).unwrap();
    assert!(run.episode_starts.len() > 3 && run.episode_starts.len() < 200);
    assert_eq!(run, run_lq_psrl(&sys, &cfg).unwrap(), "deterministic");
    let bad = LqPsrlConfig::new(0, EpisodeSchedule::Tsde, 0);
    assert!(matches!(
        run_lq_psrl(&sys, &bad),
        Err(MbrlError::InvalidConfig { field: "steps", .. })
    ));
    let bad = LqPsrlConfig::new(10, EpisodeSchedule::Fixed { len: 0 }, 0);
    assert!(run_lq_psrl(&sys, &bad).is_err());
    let mut wrong = sys.clone();
    wrong.r = vec![-1.0];
    assert!(matches!(
        run_lq_psrl(&wrong, &LqPsrlConfig::new(10, EpisodeSchedule::Tsde, 0)),
        Err(MbrlError::NotPositiveDefinite { .. })
    ));
}
