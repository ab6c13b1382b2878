//! Neural linear model: gradient checks (marginal likelihood w.r.t. `Φ`, `log α`, `log β` and
//! the network weights; the FSVI ELBO), the closed form against dense GP formulas, a 1-D fit,
//! sample consistency, typed errors and seeded reproducibility.

use std::sync::Arc;

use gprl_gp::linalg::{Cholesky, Mat};
use gprl_models::effective_dim::effective_dim_dense;
use gprl_models::nlm::config::{FsviConfig, NlmConfig};
use gprl_models::nlm::features::FeatureNet;
use gprl_models::nlm::fsvi::{fsvi_elbo, FsviBatch, FsviGrad, FsviParams, PriorAtM, SeArdPrior};
use gprl_models::nlm::objective::{
    effective_dim_factor, gram, log_marginal_likelihood, posterior, prior_effective_dim, MllGrad,
};
use gprl_models::nlm::{FsviNeuralLinear, FunctionPrior, NeuralLinear};
use gprl_models::{DynamicsModel, Encoding, ModelError, Transitions};
use gprl_nn::Cache;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn randn(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| StandardNormal.sample(rng)).collect()
}

fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

/// Central differences of `f` at `x` along every coordinate.
fn fd(x: &[f64], h: f64, mut f: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
    let mut y = x.to_vec();
    (0..x.len())
        .map(|i| {
            y[i] = x[i] + h;
            let up = f(&y);
            y[i] = x[i] - h;
            let dn = f(&y);
            y[i] = x[i];
            (up - dn) / (2.0 * h)
        })
        .collect()
}

fn assert_close(what: &str, analytic: &[f64], numeric: &[f64], tol: f64) {
    assert_eq!(analytic.len(), numeric.len(), "{what}: lengths");
    for (i, (a, b)) in analytic.iter().zip(numeric).enumerate() {
        assert!(rel_err(*a, *b) < tol, "{what}[{i}]: analytic {a} vs fd {b}");
    }
}

#[test]
fn mll_gradients_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (n, p, d) = (9, 4, 2);
    let phi = randn(&mut rng, n * p);
    let y = randn(&mut rng, n * d);
    for log_alpha in [vec![0.3, -0.4], vec![0.2]] {
        let log_beta = vec![0.5, 1.1];
        let mut g = MllGrad::default();
        log_marginal_likelihood(&phi, n, p, &y, d, &log_alpha, &log_beta, Some(&mut g)).unwrap();
        let f_phi = fd(&phi, 1e-6, |x| {
            log_marginal_likelihood(x, n, p, &y, d, &log_alpha, &log_beta, None).unwrap()
        });
        assert_close("dPhi", &g.phi, &f_phi, 1e-6);
        let f_a = fd(&log_alpha, 1e-6, |x| {
            log_marginal_likelihood(&phi, n, p, &y, d, x, &log_beta, None).unwrap()
        });
        assert_close("dlog_alpha", &g.log_alpha, &f_a, 1e-6);
        let f_b = fd(&log_beta, 1e-6, |x| {
            log_marginal_likelihood(&phi, n, p, &y, d, &log_alpha, x, None).unwrap()
        });
        assert_close("dlog_beta", &g.log_beta, &f_b, 1e-6);
    }
}

#[test]
fn mll_gradient_through_the_network_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let cfg = NlmConfig {
        hidden: vec![5, 4],
        ..NlmConfig::default()
    };
    let (n, dx, d) = (11, 3, 2);
    let net = FeatureNet::new(dx, &cfg, &mut rng).unwrap();
    let p = net.num_features();
    let x = randn(&mut rng, n * dx);
    let y = randn(&mut rng, n * d);
    let (la, lb) = (vec![0.1, -0.2], vec![0.7, 0.3]);
    let loss = |net: &FeatureNet| {
        let mut cache = Cache::default();
        let mut phi = Vec::new();
        net.features(&x, n, &mut cache, &mut phi).unwrap();
        log_marginal_likelihood(&phi, n, p, &y, d, &la, &lb, None).unwrap()
    };
    let mut cache = Cache::default();
    let mut phi = Vec::new();
    net.features(&x, n, &mut cache, &mut phi).unwrap();
    let mut g = MllGrad::default();
    log_marginal_likelihood(&phi, n, p, &y, d, &la, &lb, Some(&mut g)).unwrap();
    let mut gnet = vec![0.0; net.mlp.num_params()];
    net.backward(&mut cache, &g.phi, &mut Vec::new(), &mut gnet)
        .unwrap();
    let numeric = fd(&net.mlp.params, 1e-6, |w| {
        let mut m = net.clone();
        m.mlp.params.copy_from_slice(w);
        loss(&m)
    });
    assert_close("dtheta", &gnet, &numeric, 1e-6);
}

/// Dense GP formulas with kernel `α⁻¹ ΦΦᵀ` and noise `β⁻¹`.
#[test]
fn closed_form_equals_dense_gp() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (n, p, d) = (8, 3, 1);
    let phi = randn(&mut rng, n * p);
    let y = randn(&mut rng, n);
    let (la, lb) = (vec![0.4f64], vec![1.3f64]);
    let (alpha, beta) = (la[0].exp(), lb[0].exp());
    let k = Mat::from_fn(n, n, |i, j| {
        let dot: f64 = (0..p).map(|c| phi[i * p + c] * phi[j * p + c]).sum();
        dot / alpha + if i == j { 1.0 / beta } else { 0.0 }
    });
    let chol = Cholesky::factor_without_jitter(k.as_ref()).unwrap();
    let kinv_y = chol.solve_vec(&y);
    let quad: f64 = y.iter().zip(&kinv_y).map(|(a, b)| a * b).sum();
    let dense_lml =
        -0.5 * quad - 0.5 * chol.log_det() - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    let lml = log_marginal_likelihood(&phi, n, p, &y, d, &la, &lb, None).unwrap();
    assert!((lml - dense_lml).abs() < 1e-9, "{lml} vs {dense_lml}");
    // Weight posterior: mean α⁻¹ Φᵀ K⁻¹ y, covariance α⁻¹ I − α⁻² Φᵀ K⁻¹ Φ.
    let post = posterior(&phi, n, p, &y, d, &la, &lb).unwrap();
    let phim = Mat::from_fn(n, p, |i, c| phi[i * p + c]);
    let kinv_phi = chol.solve(phim.as_ref());
    for a in 0..p {
        let m: f64 = (0..n).map(|i| phi[i * p + a] * kinv_y[i]).sum::<f64>() / alpha;
        assert!((post.mean_of(0)[a] - m).abs() < 1e-9);
    }
    let cov = post.cov_of(0);
    for a in 0..p {
        for b in 0..p {
            let s: f64 = (0..n).map(|i| phi[i * p + a] * kinv_phi[(i, b)]).sum();
            let want = if a == b { 1.0 / alpha } else { 0.0 } - s / (alpha * alpha);
            assert!((cov[a * p + b] - want).abs() < 1e-9, "cov[{a},{b}]");
        }
    }
    // Effective dimension: the P×P forms equal the dense trace.
    let c = Mat::from_fn(n, n, |i, j| {
        k[(i, j)] - if i == j { 1.0 / beta } else { 0.0 }
    });
    let c_flat: Vec<f64> = (0..n * n).map(|t| c[(t / n, t % n)]).collect();
    let dense = effective_dim_dense(&c_flat, n, 1.0 / beta).unwrap();
    let g = gram(&phi, n, p);
    let pe = prior_effective_dim(&g, &la, &lb).unwrap();
    assert!((pe - dense).abs() < 1e-9, "{pe} vs {dense}");
    let s: Vec<f64> = (0..p * p)
        .map(|t| {
            if t / p == t % p {
                alpha.powf(-0.5)
            } else {
                0.0
            }
        })
        .collect();
    let fe = effective_dim_factor(&g, &s, 1.0 / beta).unwrap();
    assert!((fe - dense).abs() < 1e-9, "{fe} vs {dense}");
}

fn se_priors(rng: &mut ChaCha8Rng, m: usize, d: usize, tau: f64) -> Vec<PriorAtM> {
    let xs = randn(rng, m * 2);
    let prior = SeArdPrior {
        lengthscales: vec![0.8, 1.5],
        variances: vec![1.0, 0.5],
    };
    (0..d)
        .map(|j| {
            let (mut mean, cov) = prior.at(j, &xs, m).unwrap();
            mean.iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v = 0.1 * i as f64);
            PriorAtM::new(mean, &cov, tau).unwrap()
        })
        .collect()
}

#[test]
fn fsvi_elbo_gradients_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (nb, m, p, d) = (6, 7, 3, 2);
    let phi_b = randn(&mut rng, nb * p);
    let phi_m = randn(&mut rng, m * p);
    let y_b = randn(&mut rng, nb * d);
    let priors = se_priors(&mut rng, m, d, 1e-2);
    let mu = randn(&mut rng, d * p);
    let l_raw: Vec<f64> = randn(&mut rng, d * p * p).iter().map(|v| 0.3 * v).collect();
    let log_beta = vec![0.2, -0.3];
    let (tau, kw, nt) = (1e-2, 0.7, 20);
    let elbo = |phi_b: &[f64], phi_m: &[f64], mu: &[f64], l_raw: &[f64], lb: &[f64]| {
        fsvi_elbo(
            FsviBatch {
                phi_b,
                y_b: &y_b,
                n_total: nt,
                phi_m,
                priors: &priors,
            },
            FsviParams {
                mu,
                l_raw,
                log_beta: lb,
            },
            p,
            tau,
            kw,
            None,
        )
        .unwrap()
    };
    let mut g = FsviGrad::default();
    fsvi_elbo(
        FsviBatch {
            phi_b: &phi_b,
            y_b: &y_b,
            n_total: nt,
            phi_m: &phi_m,
            priors: &priors,
        },
        FsviParams {
            mu: &mu,
            l_raw: &l_raw,
            log_beta: &log_beta,
        },
        p,
        tau,
        kw,
        Some(&mut g),
    )
    .unwrap();
    let h = 1e-6;
    let tol = 1e-5;
    assert_close(
        "phi_b",
        &g.phi_b,
        &fd(&phi_b, h, |x| elbo(x, &phi_m, &mu, &l_raw, &log_beta)),
        tol,
    );
    assert_close(
        "phi_m",
        &g.phi_m,
        &fd(&phi_m, h, |x| elbo(&phi_b, x, &mu, &l_raw, &log_beta)),
        tol,
    );
    assert_close(
        "mu",
        &g.mu,
        &fd(&mu, h, |x| elbo(&phi_b, &phi_m, x, &l_raw, &log_beta)),
        tol,
    );
    let mut fl = fd(&l_raw, h, |x| elbo(&phi_b, &phi_m, &mu, x, &log_beta));
    // The upper triangle is not a parameter.
    for j in 0..d {
        for a in 0..p {
            for b in a + 1..p {
                assert!(fl[j * p * p + a * p + b].abs() < 1e-8);
                fl[j * p * p + a * p + b] = 0.0;
            }
        }
    }
    assert_close("l_raw", &g.l_raw, &fl, tol);
    assert_close(
        "log_beta",
        &g.log_beta,
        &fd(&log_beta, h, |x| elbo(&phi_b, &phi_m, &mu, &l_raw, x)),
        tol,
    );
}

/// `s' = s + sin(s) + 0.3 a + ε`, `s ~ U(−3, 3)`, `a ~ U(−1, 1)`, `ε ~ N(0, 0.05²)`.
fn sine_data(n: usize, seed: u64) -> Transitions {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Transitions::new(1, 1);
    for _ in 0..n {
        let s: f64 = rng.random_range(-3.0..3.0);
        let a: f64 = rng.random_range(-1.0..1.0);
        let e: f64 = StandardNormal.sample(&mut rng);
        t.push(&[s], &[a], &[s + s.sin() + 0.3 * a + 0.05 * e])
            .unwrap();
    }
    t
}

fn small_cfg() -> NlmConfig {
    NlmConfig {
        hidden: vec![32, 32],
        iterations: 800,
        lr: 5e-3,
        ..NlmConfig::default()
    }
}

fn fitted_sine(seed: u64) -> NeuralLinear {
    let mut m = NeuralLinear::new(Encoding::new(1, 1, &[]).unwrap(), small_cfg()).unwrap();
    m.fit(&sine_data(400, 10), &mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap();
    m
}

#[test]
fn fits_a_sine_with_calibrated_intervals() {
    let m = fitted_sine(0);
    let test = sine_data(1000, 11);
    let k = test.len();
    let mut mean = vec![0.0; k];
    let mut cov = vec![0.0; k];
    m.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    let (mut se, mut covered) = (0.0, 0);
    for i in 0..k {
        let (s, a) = (test.states[i], test.actions[i]);
        let truth = s + s.sin() + 0.3 * a;
        se += (mean[i] - truth).powi(2);
        if (test.next[i] - mean[i]).abs() <= 1.96 * cov[i].sqrt() {
            covered += 1;
        }
    }
    let rmse = (se / k as f64).sqrt();
    let coverage = covered as f64 / k as f64;
    let oracle = (0..k)
        .filter(|&i| {
            let (s, a) = (test.states[i], test.actions[i]);
            (test.next[i] - (s + s.sin() + 0.3 * a)).abs() <= 1.96 * 0.05
        })
        .count();
    eprintln!("oracle coverage {oracle}/{k}");
    eprintln!(
        "nlm sine: rmse {rmse:.4}, 95% coverage {coverage:.3}, noise sd {:.4}",
        m.noise_var()[0].sqrt()
    );
    assert!(rmse < 0.05, "rmse {rmse}");
    assert!(coverage >= 0.9, "coverage {coverage}");
    let nv = m.noise_var()[0];
    assert!(
        nv > 0.02f64.powi(2) && nv < 0.1f64.powi(2),
        "noise var {nv}"
    );
    let dt = m.effective_dim(&sine_data(200, 10)).unwrap();
    assert!(dt > 1.0 && dt <= 33.0, "d~ {dt}");
}

#[test]
fn samples_are_consistent_functions_and_average_to_the_mean() {
    let m = fitted_sine(0);
    let states = [-2.0, 0.0, 1.5];
    let actions = [0.5, -0.5, 0.0];
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let s1 = m.sample(&mut rng).unwrap();
    let s2 = m.sample(&mut rng).unwrap();
    let (mut a, mut b, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let mut r = [0.0; 3];
    s1.predict(&states, &actions, &mut a, &mut r).unwrap();
    s1.predict(&states, &actions, &mut b, &mut r).unwrap();
    s2.predict(&states, &actions, &mut c, &mut r).unwrap();
    assert_eq!(a, b, "one sample is one function");
    assert_ne!(a, c, "two samples differ");
    // Row independence: a single row predicts what it predicted inside the batch.
    let mut one = [0.0];
    s1.predict(&states[1..2], &actions[1..2], &mut one, &mut r[..1])
        .unwrap();
    assert!((one[0] - a[1]).abs() < 1e-12);
    // Δ sample + s = state-model sample.
    let ds = m.sample_delta(&mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let full = m.sample(&mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let mut delta = [0.0; 3];
    ds.delta(&states, &actions, &mut delta).unwrap();
    full.predict(&states, &actions, &mut a, &mut r).unwrap();
    for i in 0..3 {
        assert!((states[i] + delta[i] - a[i]).abs() < 1e-12);
    }
    // Mean model = predictive mean; sample average → mean, sample spread → epistemic var.
    let (mut mean, mut cov) = ([0.0; 3], [0.0; 3]);
    m.predict(&states, &actions, &mut mean, &mut cov).unwrap();
    m.mean_model()
        .unwrap()
        .predict(&states, &actions, &mut a, &mut r)
        .unwrap();
    for i in 0..3 {
        assert!((a[i] - mean[i]).abs() < 1e-12);
    }
    let (mut dm, mut dv) = ([0.0; 3], [0.0; 3]);
    m.predict_delta(&states, &actions, &mut dm, &mut dv)
        .unwrap();
    let ns = 400;
    let mut acc = [0.0; 3];
    let mut acc2 = [0.0; 3];
    for _ in 0..ns {
        m.sample_delta(&mut rng)
            .unwrap()
            .delta(&states, &actions, &mut delta)
            .unwrap();
        for i in 0..3 {
            acc[i] += delta[i] / ns as f64;
            acc2[i] += (delta[i] - dm[i]).powi(2) / ns as f64;
        }
    }
    for i in 0..3 {
        assert!((acc[i] - dm[i]).abs() < 4.0 * (dv[i] / ns as f64).sqrt() + 1e-12);
        assert!(
            acc2[i] > 0.7 * dv[i] && acc2[i] < 1.3 * dv[i],
            "{} vs {}",
            acc2[i],
            dv[i]
        );
        assert!((cov[i] - dv[i] - m.noise_var()[0]).abs() < 1e-12);
    }
}

#[test]
fn same_seed_same_bytes() {
    let cfg = NlmConfig {
        hidden: vec![16],
        iterations: 200,
        batch_size: 64,
        ..NlmConfig::default()
    };
    let data = sine_data(150, 3);
    let pred = |seed| {
        let mut m = NeuralLinear::new(Encoding::new(1, 1, &[]).unwrap(), cfg.clone()).unwrap();
        m.fit(&data, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        let (mut mean, mut cov) = (vec![0.0; 150], vec![0.0; 150]);
        m.predict(&data.states, &data.actions, &mut mean, &mut cov)
            .unwrap();
        let mut s = vec![0.0; 150];
        m.sample(&mut ChaCha8Rng::seed_from_u64(1))
            .unwrap()
            .predict(&data.states, &data.actions, &mut s, &mut vec![0.0; 150])
            .unwrap();
        mean.iter()
            .chain(&cov)
            .chain(&s)
            .map(|v| v.to_bits())
            .collect::<Vec<u64>>()
    };
    assert_eq!(pred(7), pred(7));
    assert_ne!(pred(7), pred(8));
}

#[test]
fn bad_input_gives_typed_errors() {
    let enc = Encoding::new(1, 1, &[]).unwrap();
    let bad = NlmConfig {
        hidden: vec![],
        ..NlmConfig::default()
    };
    assert!(matches!(
        NeuralLinear::new(enc.clone(), bad),
        Err(ModelError::InvalidConfig { .. })
    ));
    let bad_lr = NlmConfig {
        lr: f64::NAN,
        ..NlmConfig::default()
    };
    assert!(matches!(
        NeuralLinear::new(enc.clone(), bad_lr),
        Err(ModelError::InvalidConfig { .. })
    ));
    let cfg = NlmConfig {
        hidden: vec![8],
        iterations: 20,
        ..NlmConfig::default()
    };
    let mut m = NeuralLinear::new(enc.clone(), cfg.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut mean, mut cov) = ([0.0; 1], [0.0; 1]);
    assert!(matches!(
        m.predict(&[0.0], &[0.0], &mut mean, &mut cov),
        Err(ModelError::NotFitted { .. })
    ));
    assert!(m.sample(&mut rng).is_err());
    assert!(matches!(
        m.fit(&Transitions::new(1, 1), &mut rng),
        Err(ModelError::InvalidConfig { .. })
    ));
    let mut nan = sine_data(10, 0);
    nan.states[3] = f64::NAN;
    assert!(matches!(
        m.fit(&nan, &mut rng),
        Err(ModelError::NonFinite { .. })
    ));
    let wrong = Transitions {
        state_dim: 2,
        action_dim: 1,
        states: vec![0.0; 4],
        actions: vec![0.0; 2],
        next: vec![0.0; 4],
    };
    assert!(matches!(
        m.fit(&wrong, &mut rng),
        Err(ModelError::ShapeMismatch { .. })
    ));
    let data = sine_data(20, 0);
    assert!(matches!(
        m.fit_residual(&data, &[0.0; 19], &mut rng),
        Err(ModelError::ShapeMismatch { .. })
    ));
    m.fit(&data, &mut rng).unwrap();
    assert!(matches!(
        m.predict(&[f64::NAN], &[0.0], &mut mean, &mut cov),
        Err(ModelError::NonFinite { .. })
    ));
    assert!(matches!(
        m.predict(&[0.0, 1.0], &[0.0], &mut mean, &mut cov),
        Err(ModelError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        m.predict(&[0.0], &[0.0], &mut mean, &mut [0.0; 2]),
        Err(ModelError::ShapeMismatch { .. })
    ));
    let s = m.sample(&mut rng).unwrap();
    assert!(s
        .predict(&[f64::INFINITY], &[0.0], &mut [0.0], &mut [0.0])
        .is_err());
    assert!(s
        .predict(&[0.0], &[0.0], &mut [0.0; 2], &mut [0.0])
        .is_err());
    // FSVI: the measurement box must match d_s + d_a.
    let fcfg = FsviConfig {
        nlm: cfg,
        measurement_low: vec![-1.0],
        measurement_high: vec![1.0],
        ..FsviConfig::default()
    };
    let prior: Arc<dyn FunctionPrior> = Arc::new(SeArdPrior {
        lengthscales: vec![1.0, 1.0],
        variances: vec![1.0],
    });
    assert!(matches!(
        FsviNeuralLinear::new(enc, fcfg, prior),
        Err(ModelError::ShapeMismatch { .. })
    ));
}

#[test]
fn residual_fit_learns_what_the_base_misses() {
    let data = sine_data(200, 12);
    // The base model knows s + sin(s); the residual is 0.3 a.
    let base: Vec<f64> = data.states.iter().map(|s| s.sin()).collect();
    let cfg = NlmConfig {
        hidden: vec![16, 16],
        iterations: 600,
        ..NlmConfig::default()
    };
    let mut m = NeuralLinear::new(Encoding::new(1, 1, &[]).unwrap(), cfg).unwrap();
    m.fit_residual(&data, &base, &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    let states = [-2.0, 0.0, 2.0, 1.0];
    let actions = [-0.8, 0.4, 0.9, 0.0];
    let (mut mean, mut var) = ([0.0; 4], [0.0; 4]);
    m.predict_delta(&states, &actions, &mut mean, &mut var)
        .unwrap();
    for i in 0..4 {
        assert!((mean[i] - 0.3 * actions[i]).abs() < 0.05, "{mean:?}");
        assert!(var[i] >= 0.0 && var[i] < 0.01);
    }
}

#[test]
fn fsvi_fits_a_sine_with_an_se_prior() {
    let cfg = FsviConfig {
        nlm: NlmConfig {
            hidden: vec![16, 16],
            iterations: 600,
            lr: 5e-3,
            ..NlmConfig::default()
        },
        measurement_low: vec![-3.0, -1.0],
        measurement_high: vec![3.0, 1.0],
        measurement_uniform: 16,
        measurement_data: 8,
        ..FsviConfig::default()
    };
    let prior = Arc::new(SeArdPrior {
        lengthscales: vec![1.0, 1.0],
        variances: vec![1.0],
    });
    let mut m = FsviNeuralLinear::new(Encoding::new(1, 1, &[]).unwrap(), cfg, prior).unwrap();
    let data = sine_data(200, 10);
    let summary = m.fit(&data, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert!(summary.objective.is_finite());
    let test = sine_data(200, 11);
    let k = test.len();
    let (mut mean, mut cov) = (vec![0.0; k], vec![0.0; k]);
    m.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    let mut se = 0.0;
    let mut covered = 0;
    for i in 0..k {
        let (s, a) = (test.states[i], test.actions[i]);
        se += (mean[i] - (s + s.sin() + 0.3 * a)).powi(2);
        covered += usize::from((test.next[i] - mean[i]).abs() <= 1.96 * cov[i].sqrt());
    }
    let rmse = (se / k as f64).sqrt();
    eprintln!("fsvi sine: rmse {rmse:.4}, 95% coverage {covered}/{k}");
    assert!(rmse < 0.2, "fsvi rmse {rmse}");
    assert!(covered as f64 / k as f64 > 0.8, "coverage {covered}/{k}");
    let dt = m.effective_dim(&data).unwrap();
    assert!(dt > 0.0 && dt <= 17.0, "{dt}");
    let s = m.sample(&mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    s.predict(&[0.0, 1.0], &[0.0, 0.0], &mut a, &mut [0.0; 2])
        .unwrap();
    s.predict(&[0.0, 1.0], &[0.0, 0.0], &mut b, &mut [0.0; 2])
        .unwrap();
    assert_eq!(a, b);
}

/// Two outputs, an angle: a damped pendulum `θ' = θ + 0.1 ω`, `ω' = ω + 0.1 (−sin θ + a)`.
#[test]
fn multi_output_with_an_angle_has_a_diagonal_covariance() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut data = Transitions::new(2, 1);
    for _ in 0..300 {
        let th: f64 = rng.random_range(-3.1..3.1);
        let om: f64 = rng.random_range(-2.0..2.0);
        let a: f64 = rng.random_range(-1.0..1.0);
        let e: [f64; 2] = [
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
        ];
        let next = [
            th + 0.1 * om + 0.01 * e[0],
            om + 0.1 * (a - th.sin()) + 0.01 * e[1],
        ];
        data.push(&[th, om], &[a], &next).unwrap();
    }
    let cfg = NlmConfig {
        hidden: vec![32, 32],
        iterations: 600,
        lr: 5e-3,
        ..NlmConfig::default()
    };
    let mut m = NeuralLinear::new(Encoding::new(2, 1, &[0]).unwrap(), cfg).unwrap();
    m.fit(&data, &mut rng).unwrap();
    let (la, lb) = m.log_alpha_beta().unwrap();
    assert_eq!((la.len(), lb.len()), (2, 2));
    let states = [0.5, 1.0, -2.0, -0.5];
    let actions = [0.3, -0.7];
    let (mut mean, mut cov) = ([0.0; 4], [0.0; 8]);
    m.predict(&states, &actions, &mut mean, &mut cov).unwrap();
    for k in 0..2 {
        let (th, om, a) = (states[2 * k], states[2 * k + 1], actions[k]);
        assert!((mean[2 * k] - (th + 0.1 * om)).abs() < 0.02, "{mean:?}");
        assert!(
            (mean[2 * k + 1] - (om + 0.1 * (a - th.sin()))).abs() < 0.02,
            "{mean:?}"
        );
        let c = &cov[4 * k..4 * k + 4];
        assert_eq!((c[1], c[2]), (0.0, 0.0));
        assert!(c[0] > 0.0 && c[3] > 0.0);
    }
    let nv = m.noise_var();
    assert!(nv.iter().all(|v| *v > 0.0 && *v < 1e-3), "{nv:?}");
    let dt = m.effective_dim(&data).unwrap();
    assert!(dt > 2.0 && dt <= 2.0 * 33.0, "{dt}");
}
