//! Central finite differences against the analytic SVGP ELBO gradient, for every parameter
//! group (kernel hyperparameters, inducing inputs, q(v) mean and Cholesky factor, prior mean,
//! likelihood noise). Criterion: the relative error of each group's gradient vector,
//! ‖g_fd − g‖ / ‖g‖, is below 1e-5, and so is every entry's error relative to the group norm.

use faer::Mat;
use gprl_gp::kernels::KernelSpec;
use gprl_gp::mean::MeanSpec;
use gprl_gp::svgp::{Svgp, SvgpConfig};
use gprl_gp::GpModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn problem(n: usize, d: usize, m: usize, mean: MeanSpec, seed: u64) -> (Svgp, Mat<f64>, Vec<f64>) {
    problem_with(n, d, m, mean, seed, None)
}

fn problem_with(
    n: usize,
    d: usize,
    m: usize,
    mean: MeanSpec,
    seed: u64,
    kernel: Option<KernelSpec>,
) -> (Svgp, Mat<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| rng.random_range(-2.0..2.0));
    let y: Vec<f64> = (0..n)
        .map(|i| (x[(i, 0)] * 1.3).sin() + 0.1 * rng.random_range(-1.0f64..1.0))
        .collect();
    let spec = KernelSpec::Scale {
        variance: 1.7,
        inner: Box::new(KernelSpec::SquaredExponential {
            lengthscales: (0..d).map(|k| 0.8 + 0.3 * k as f64).collect(),
            variance: None,
        }),
    };
    let spec = kernel.unwrap_or(spec);
    let cfg = SvgpConfig {
        jitter: 1e-6,
        ..SvgpConfig::default()
    };
    let z = Mat::from_fn(m, d, |_, _| rng.random_range(-2.0..2.0));
    let mut gp =
        Svgp::from_parts(&cfg, spec.build().unwrap(), z, mean.build().unwrap(), 0.3).unwrap();
    let q_mu: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
    let q_sqrt = Mat::from_fn(m, m, |i, j| {
        if i == j {
            0.5 + rng.random_range(0.0..0.5) * if i % 3 == 0 { -1.0 } else { 1.0 }
        } else if i > j {
            0.2 * rng.random_range(-1.0..1.0)
        } else {
            0.0
        }
    });
    gp.set_variational(&q_mu, q_sqrt.as_ref()).unwrap();
    (gp, x, y)
}

/// `stride`: check every `stride`-th entry of q_sqrt (all other parameters are all checked).
fn check(gp: &mut Svgp, x: &Mat<f64>, y: &[f64], n_total: usize, stride: usize) {
    let (_, g) = gp.elbo_and_grad(x.as_ref(), y, n_total).unwrap();
    let g = g.clone();
    let an = gp.flat_grad(&g).unwrap();
    let names = gp.param_names();
    let p0 = gp.params();
    let h = 1e-5;
    let mut fd = vec![0.0; p0.len()];
    let skip = |i: usize| names[i].starts_with("q_sqrt") && i % stride != 0;
    for i in 0..p0.len() {
        if skip(i) {
            fd[i] = an[i];
            continue;
        }
        let mut p = p0.clone();
        p[i] = p0[i] + h;
        gp.set_params(&p).unwrap();
        let fp = gp.elbo(x.as_ref(), y, n_total).unwrap();
        p[i] = p0[i] - h;
        gp.set_params(&p).unwrap();
        let fm = gp.elbo(x.as_ref(), y, n_total).unwrap();
        fd[i] = (fp - fm) / (2.0 * h);
    }
    gp.set_params(&p0).unwrap();
    // groups by name prefix
    let group = |n: &str| -> String {
        for g in ["kernel", "inducing", "q_mu", "q_sqrt", "mean", "likelihood"] {
            if n.starts_with(g) {
                return g.to_string();
            }
        }
        n.to_string()
    };
    let mut groups: Vec<String> = names.iter().map(|n| group(n)).collect();
    groups.dedup();
    for gname in groups {
        let idx: Vec<usize> = (0..names.len())
            .filter(|&i| group(&names[i]) == gname)
            .collect();
        let norm = idx.iter().map(|&i| an[i] * an[i]).sum::<f64>().sqrt();
        let err = idx
            .iter()
            .map(|&i| (an[i] - fd[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(norm > 0.0, "group {gname} has a zero gradient");
        assert!(
            err / norm < 1e-5,
            "group {gname}: relative error {:.3e}",
            err / norm
        );
        for &i in &idx {
            assert!(
                (an[i] - fd[i]).abs() / norm < 1e-5,
                "{}: analytic {} fd {}",
                names[i],
                an[i],
                fd[i]
            );
        }
    }
}

#[test]
fn svgp_elbo_gradient_matches_finite_differences() {
    let (mut gp, x, y) = problem(
        30,
        2,
        7,
        MeanSpec::Linear {
            weights: vec![0.3, -0.2],
            bias: 0.1,
        },
        1,
    );
    check(&mut gp, &x, &y, 90, 1);
}

#[test]
fn svgp_elbo_gradient_blocked_cholesky_path() {
    // M = 70 > the reverse-Cholesky block size (64): exercises the blocked sweep
    let (mut gp, x, y) = problem(25, 3, 70, MeanSpec::Constant { value: 0.4 }, 2);
    check(&mut gp, &x, &y, 25, 13);
}

#[test]
fn svgp_elbo_gradient_generic_kernel_path() {
    // a kernel without the fused SE fast path: goes through `Kernel::backward`
    let k = KernelSpec::Sum {
        kernels: vec![
            KernelSpec::Matern52 {
                lengthscales: vec![0.9, 1.4],
                variance: Some(0.8),
            },
            KernelSpec::SquaredExponential {
                lengthscales: vec![1.2, 0.7],
                variance: Some(0.5),
            },
        ],
    };
    let (mut gp, x, y) = problem_with(20, 2, 6, MeanSpec::Constant { value: -0.1 }, 3, Some(k));
    check(&mut gp, &x, &y, 40, 1);
}
