//! Central finite differences against the analytic gradient of the deep GP's doubly stochastic
//! ELBO, with the Monte Carlo noise ε fixed by seeding (so the estimator is a smooth function
//! of the parameters). Every parameter group of every layer is checked: relative error of the
//! group's gradient vector below 1e-5, and every entry's error relative to the group norm too.

use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::svgp::InducingInit;
use gprl_gp::GpModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn dgp_elbo_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (n, d) = (12, 3);
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| rng.random_range(-1.5..1.5));
    let y: Vec<f64> = (0..n)
        .map(|i| if x[(i, 0)] < 0.0 { 1.0 } else { -1.0 } + 0.05 * rng.random_range(-1.0f64..1.0))
        .collect();
    let cfg = DeepGpConfig {
        num_layers: 3,
        hidden_units: 2,
        num_inducing: 5,
        num_samples: 3,
        inducing_init: InducingInit::RandomSubset,
        hidden_q_sqrt_init: 0.3,
        ..DeepGpConfig::default()
    };
    let mut gp = DeepGp::new(&cfg, x.as_ref(), &y).unwrap();
    // move every parameter away from its initial value
    let mut p = gp.params();
    for v in p.iter_mut() {
        *v += 0.1 * rng.random_range(-1.0..1.0);
    }
    gp.set_params(&p).unwrap();
    let seed = 42;
    let n_total = 30;
    let (_, an) = gp
        .elbo_and_grad_seeded(x.as_ref(), &y, n_total, seed)
        .unwrap();
    let names = gp.param_names();
    let p0 = gp.params();
    assert_eq!(an.len(), p0.len());
    let h = 1e-5;
    let mut fd = vec![0.0; p0.len()];
    for i in 0..p0.len() {
        let mut q = p0.clone();
        q[i] = p0[i] + h;
        gp.set_params(&q).unwrap();
        let fp = gp.elbo_seeded(x.as_ref(), &y, n_total, seed).unwrap();
        q[i] = p0[i] - h;
        gp.set_params(&q).unwrap();
        let fm = gp.elbo_seeded(x.as_ref(), &y, n_total, seed).unwrap();
        fd[i] = (fp - fm) / (2.0 * h);
    }
    gp.set_params(&p0).unwrap();
    // group: "layer{l}.unit{j}.{kind}" with kind in kernel / inducing / q_mu / q_sqrt / mean
    let group = |s: &str| -> String {
        let parts: Vec<&str> = s.splitn(3, '.').collect();
        if parts.len() < 3 {
            return s.to_string();
        }
        let kind = parts[2].split(['.', '[']).next().unwrap_or("");
        format!("{}.{}.{}", parts[0], parts[1], kind)
    };
    let mut groups: Vec<String> = names.iter().map(|s| group(s)).collect();
    groups.dedup();
    assert!(groups.len() >= 5 * 5, "{groups:?}");
    for g in groups {
        let idx: Vec<usize> = (0..names.len())
            .filter(|&i| group(&names[i]) == g)
            .collect();
        let norm = idx.iter().map(|&i| an[i] * an[i]).sum::<f64>().sqrt();
        let err = idx
            .iter()
            .map(|&i| (an[i] - fd[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(norm > 0.0, "group {g} has a zero gradient");
        assert!(
            err / norm < 1e-5,
            "group {g}: relative error {:.3e}",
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
