//! M-steps against closed-form weighted statistics.
#![allow(clippy::needless_range_loop)]

use faer::Mat;
use gprl_control::priors::{
    weighted_moments, Coloured, Gaussian, MatrixNormal, TimeKernel, TimeKernelKind, MSTEP_JITTER,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn weights(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let w: Vec<f64> = (0..k).map(|_| rng.random::<f64>().powi(2)).collect();
    let s: f64 = w.iter().sum();
    w.iter().map(|v| v / s).collect()
}

#[test]
fn gaussian_m_step_is_the_weighted_mean_and_biased_covariance() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (k, n) = (40, 4);
    let xs: Vec<f64> = (0..k * n)
        .map(|_| rng.random::<f64>() * 3.0 - 1.0)
        .collect();
    let w = weights(&mut rng, k);
    let mut g = Gaussian::isotropic(vec![0.0; n], 1.0, false).unwrap();
    assert!(!g.m_step(&xs, &w, true));
    for i in 0..n {
        let mu: f64 = (0..k).map(|s| w[s] * xs[s * n + i]).sum();
        assert!((g.mean[i] - mu).abs() < 1e-12);
        for j in 0..n {
            let muj: f64 = (0..k).map(|s| w[s] * xs[s * n + j]).sum();
            let c: f64 = (0..k)
                .map(|s| w[s] * (xs[s * n + i] - mu) * (xs[s * n + j] - muj))
                .sum();
            assert!((g.cov[(i, j)] - c).abs() < 1e-12);
        }
    }
    let (_, dcov) = weighted_moments(&xs, &w, n, true);
    for i in 0..n {
        for j in 0..n {
            if i == j {
                assert!((dcov[(i, i)] - g.cov[(i, i)]).abs() < 1e-12);
            } else {
                assert_eq!(dcov[(i, j)], 0.0);
            }
        }
    }
}

#[test]
fn failed_covariance_fit_reverts_with_jitter() {
    // two distinct samples in 3-D: the weighted covariance has rank 1
    let xs = vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0];
    let w = vec![0.5, 0.5];
    let mut g = Gaussian::isotropic(vec![0.0; 3], 0.7, false).unwrap();
    assert!(g.m_step(&xs, &w, true));
    assert!((g.cov[(0, 0)] - (0.7 + MSTEP_JITTER)).abs() < 1e-15);
    assert_eq!(g.mean, vec![0.5, 1.0, 1.5]);

    let mut k = TimeKernel::new(TimeKernelKind::Matern32, 0.3, 1.0, 1.0);
    k.jitter = 0.0;
    let t: Vec<f64> = (0..5).map(|i| 0.1 * i as f64).collect();
    let mut m = MatrixNormal::new(k, t, vec![0.0], vec![1.0], false).unwrap();
    let before = m.cov_in.clone();
    let xs = vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    assert!(m.m_step(&xs, &w, true));
    for i in 0..5 {
        assert!((m.cov_in[(i, i)] - before[(i, i)] - MSTEP_JITTER).abs() < 1e-14);
    }
}

#[test]
fn matrix_normal_m_step_matches_the_closed_form_row_covariance() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (k, t, d) = (30, 6, 2);
    let mean_fn = vec![0.5, -1.0];
    let cov_out = vec![2.0, 0.5];
    let kern = TimeKernel::new(TimeKernelKind::Se, 0.2, 1.0, 1.0);
    let times: Vec<f64> = (0..t).map(|i| 0.05 * i as f64).collect();
    let mut m = MatrixNormal::new(kern, times, mean_fn.clone(), cov_out.clone(), false).unwrap();
    let xs: Vec<f64> = (0..k * t * d)
        .map(|_| rng.random::<f64>() * 2.0 - 1.0)
        .collect();
    let w = weights(&mut rng, k);
    assert!(!m.m_step(&xs, &w, true));
    let n = t * d;
    // M = Σ w (X − mean_fn)
    let mut mm = vec![0.0; n];
    for s in 0..k {
        for i in 0..n {
            mm[i] += w[s] * (xs[s * n + i] - mean_fn[i % d]);
        }
    }
    for i in 0..n {
        assert!((m.mean[i] - mm[i]).abs() < 1e-12);
    }
    // Σ_in = Σ w (X − M) Σ_out⁻¹ (X − M)ᵀ / d
    let mut c = Mat::<f64>::zeros(t, t);
    for s in 0..k {
        for a in 0..t {
            for b in 0..t {
                let mut acc = 0.0;
                for j in 0..d {
                    let da = xs[s * n + a * d + j] - mean_fn[j] - mm[a * d + j];
                    let db = xs[s * n + b * d + j] - mean_fn[j] - mm[b * d + j];
                    acc += da * db / cov_out[j];
                }
                c[(a, b)] += w[s] * acc / d as f64;
            }
        }
    }
    for a in 0..t {
        for b in 0..t {
            assert!((m.cov_in[(a, b)] - c[(a, b)]).abs() < 1e-12);
        }
    }
    // MPPI-style: mean only
    let before = m.cov_in.clone();
    m.m_step(&xs, &vec![1.0 / k as f64; k], false);
    assert_eq!(m.cov_in, before);
}

#[test]
fn coloured_m_step_fits_weighted_mean_and_std() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (k, t) = (20, 8);
    let mut c = Coloured::new(t, vec![0.0], vec![1.0], 2.0);
    let xs: Vec<f64> = (0..k * t).map(|_| rng.random::<f64>()).collect();
    let w = weights(&mut rng, k);
    c.m_step(&xs, &w, true);
    for i in 0..t {
        let mu: f64 = (0..k).map(|s| w[s] * xs[s * t + i]).sum();
        let var: f64 = (0..k).map(|s| w[s] * (xs[s * t + i] - mu).powi(2)).sum();
        assert!((c.mean[i] - mu).abs() < 1e-12);
        assert!((c.std[i] - var.sqrt()).abs() < 1e-12);
    }
}

#[test]
fn failed_factorisations_are_typed_errors() {
    use gprl_control::ControlError;
    // a singular covariance is refused without jitter (the caller decides what to do)
    let ones = Mat::from_fn(3, 3, |_, _| 1.0);
    match Gaussian::new(vec![0.0; 3], ones, false) {
        Err(ControlError::NotPositiveDefinite { jitter, .. }) => assert_eq!(jitter, 0.0),
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    let nan = Mat::from_fn(2, 2, |i, j| if i == j { f64::NAN } else { 0.0 });
    assert!(matches!(
        Gaussian::new(vec![0.0; 2], nan.clone(), false),
        Err(ControlError::NonFinite { .. })
    ));
    // an indefinite row covariance fails at the last rung: 1e-2 × the mean diagonal (2)
    let k = TimeKernel::new(TimeKernelKind::Se, 0.2, 1.0, 1.0);
    let mut m = MatrixNormal::new(k, vec![0.0, 0.1], vec![0.0], vec![1.0], false).unwrap();
    let indefinite = Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 5.0 });
    match m.set_cov_in(indefinite) {
        Err(ControlError::NotPositiveDefinite { jitter, .. }) => {
            assert!((jitter - 2e-2).abs() < 1e-15, "{jitter}")
        }
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    assert!(matches!(
        m.set_cov_in(nan),
        Err(ControlError::NonFinite { .. })
    ));
}

#[test]
fn a_singular_row_covariance_takes_gps_first_jitter_rung() {
    // all-ones (rank 1, mean diagonal 1): the unjittered factor fails and gp's ladder
    // (gprl_gp::linalg::JITTER_LADDER) adds 1e-8 — control's own ladder used to add 1e-10.
    let k = TimeKernel::new(TimeKernelKind::Se, 0.2, 1.0, 1.0);
    let mut m = MatrixNormal::new(k, vec![0.0, 0.1, 0.2], vec![0.0], vec![1.0], false).unwrap();
    m.set_cov_in(Mat::from_fn(3, 3, |_, _| 1.0)).unwrap();
    let l = m.chol_in();
    let llt00 = l[(0, 0)] * l[(0, 0)];
    assert_eq!(gprl_gp::linalg::JITTER_LADDER[1], 1e-8);
    assert!((llt00 - 1.0 - 1e-8).abs() < 1e-15, "jitter {}", llt00 - 1.0);
}
