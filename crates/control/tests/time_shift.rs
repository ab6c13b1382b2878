//! The GP time shift of the slides' appendix: shifting a posterior conditioned on (unknown)
//! observations over the old window gives exactly the posterior of direct GP conditioning on
//! those observations, evaluated on the new window (closed form, no Monte Carlo).

use gprl_control::priors::{MatrixNormal, TimeKernel, TimeKernelKind};

fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn prior(kind: TimeKernelKind, t: Vec<f64>, d: usize) -> MatrixNormal {
    let mut k = TimeKernel::new(kind, 0.4, 1.3, 0.9);
    k.jitter = 0.0;
    let mut m = MatrixNormal::new(k, t, vec![0.25; d], vec![1.0; d], false).unwrap();
    m.shift_jitter = 0.0;
    m
}

fn obs(t: &[f64], d: usize) -> Vec<f64> {
    t.iter()
        .flat_map(|&s| (0..d).map(move |j| (3.0 * s + j as f64).sin() + 0.3 * s))
        .collect()
}

#[test]
fn shifted_posterior_equals_direct_conditioning() {
    let dt = 0.05;
    for kind in [
        TimeKernelKind::Matern12,
        TimeKernelKind::Matern32,
        TimeKernelKind::Matern52,
        TimeKernelKind::Periodic,
    ] {
        for shift in [1usize, 5, 12] {
            let d = 2;
            let t_old: Vec<f64> = (0..20).map(|i| dt * i as f64).collect();
            let t_new: Vec<f64> = (0..20).map(|i| dt * (i + shift) as f64).collect();
            // observations over (a subset of) the old window, noise variance 0.05
            let t_obs: Vec<f64> = t_old.iter().step_by(3).copied().collect();
            let y = obs(&t_obs, d);
            let mut old = prior(kind, t_old.clone(), d);
            old.condition(&t_obs, &y, 0.05).unwrap();
            let mut direct = prior(kind, t_new.clone(), d);
            direct.condition(&t_obs, &y, 0.05).unwrap();

            let mut shifted = old.clone();
            shifted.shift_to(&t_new, 1.0, None).unwrap();
            let em = max_abs(&shifted.full_mean(), &direct.full_mean());
            let n = t_new.len();
            let mut ec: f64 = 0.0;
            for i in 0..n {
                for j in 0..n {
                    ec = ec.max((shifted.cov_in[(i, j)] - direct.cov_in[(i, j)]).abs());
                }
            }
            // The periodic K_pp is singular (the 0.95 s window is longer than the 0.9 s period,
            // so t = 0 and t = 0.9 have the same row): its factor takes the first rung of gp's
            // jitter ladder, 1e-8 × the mean diagonal 1.3, and the shifted moments are off by
            // that order (measured: mean 8.1e-9, covariance 2.5e-8). The other kernels are exact
            // to rounding (< 4e-14).
            let tol = if kind == TimeKernelKind::Periodic {
                1e-7
            } else {
                1e-8
            };
            assert!(em < tol, "{kind:?} shift {shift}: mean error {em}");
            assert!(ec < tol, "{kind:?} shift {shift}: cov error {ec}");

            // on the overlap the shifted mean is the old mean
            let overlap = 20 - shift;
            let m_old = old.full_mean();
            let m_new = shifted.full_mean();
            assert!(max_abs(&m_new[..overlap * d], &m_old[shift * d..]) < 1e-8);
        }
    }
}

#[test]
fn anneal_interpolates_between_posterior_and_prior_covariance() {
    let dt = 0.05;
    let t_old: Vec<f64> = (0..15).map(|i| dt * i as f64).collect();
    let t_new: Vec<f64> = (0..15).map(|i| dt * (i + 1) as f64).collect();
    let mut old = prior(TimeKernelKind::Matern52, t_old.clone(), 1);
    old.condition(&t_old, &obs(&t_old, 1), 0.1).unwrap();
    let (_, c1) = old.shifted_moments(&t_new, 1.0, None).unwrap();
    let (_, c0) = old.shifted_moments(&t_new, 0.0, None).unwrap();
    let (_, ch) = old.shifted_moments(&t_new, 0.5, None).unwrap();
    let k_nn = old.kernel.gram(&t_new);
    for i in 0..15 {
        for j in 0..15 {
            assert!((c0[(i, j)] - k_nn[(i, j)]).abs() < 1e-12);
            assert!((ch[(i, j)] - 0.5 * (c0[(i, j)] + c1[(i, j)])).abs() < 1e-10);
        }
    }
}

#[test]
fn white_noise_shift_is_a_plain_shift_with_prior_fill() {
    let dt = 0.1;
    let t_old: Vec<f64> = (0..6).map(|i| dt * i as f64).collect();
    let t_new: Vec<f64> = (0..6).map(|i| dt * (i + 2) as f64).collect();
    let k = TimeKernel::new(TimeKernelKind::White, 1.0, 2.0, 1.0);
    let mut m = MatrixNormal::new(k, t_old, vec![0.0], vec![1.0], false).unwrap();
    m.shift_jitter = 0.0;
    m.mean = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let mut cov = m.cov_in.clone();
    for i in 0..6 {
        cov[(i, i)] = 0.1 * (i + 1) as f64;
    }
    m.set_cov_in(cov).unwrap();
    m.shift_to(&t_new, 1.0, Some((&[-10.0], &[10.0]))).unwrap();
    assert!(max_abs(&m.mean, &[3.0, 4.0, 5.0, 6.0, 0.0, 0.0]) < 1e-12);
    let diag: Vec<f64> = (0..6).map(|i| m.cov_in[(i, i)]).collect();
    assert!(max_abs(&diag, &[0.3, 0.4, 0.5, 0.6, 2.0, 2.0]) < 1e-12);
}

#[test]
fn shift_clips_the_mean_to_the_bounds_and_caches_consistently() {
    let dt = 0.05;
    let t0: Vec<f64> = (0..10).map(|i| dt * i as f64).collect();
    let mut m = prior(TimeKernelKind::Matern32, t0.clone(), 1);
    m.condition(&t0, &[5.0; 10], 0.01).unwrap();
    let mut a = m.clone();
    // two single-step shifts (second one hits the cache) equal two fresh computations
    let t1: Vec<f64> = t0.iter().map(|t| t + dt).collect();
    let t2: Vec<f64> = t1.iter().map(|t| t + dt).collect();
    a.shift_to(&t1, 0.7, None).unwrap();
    a.shift_to(&t2, 0.7, None).unwrap();
    let (m1, c1) = m.shifted_moments(&t1, 0.7, None).unwrap();
    let mut b = m.clone();
    b.t = t1.clone();
    b.mean = m1;
    b.set_cov_in(c1).unwrap();
    let (m2, _) = b.shifted_moments(&t2, 0.7, None).unwrap();
    assert!(max_abs(&a.mean, &m2) < 1e-10);
    // clipping
    let mut c = m.clone();
    c.shift_to(&t1, 1.0, Some((&[-2.0], &[2.0]))).unwrap();
    assert!(c.full_mean().iter().all(|v| *v <= 2.0 + 1e-12));
}
