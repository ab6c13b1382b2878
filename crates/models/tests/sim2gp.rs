//! SIM2GP: the Laplace posterior against closed forms, the GP view against the weight view, the
//! MAP fit, samples, bad input, the effective dimension, model files; the nominal model.

use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use gprl_models::data::wrap_angle;
use gprl_models::effective_dim::effective_dim_dense;
use gprl_models::sim2gp::{NoiseModel, Parameterisation, PriorScale, SampleKind};
use gprl_models::{
    DynamicsModel, ModelError, Nominal, Sim2Gp, Sim2GpConfig, Simulator, Transitions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const DT: f64 = 0.05;

/// `s' = s + A(s, a) θ`, `A = dt [[s₁, 0, 0], [0, s₀, a]]`: linear in `θ`.
struct LinearSim {
    params: Vec<f64>,
}

impl LinearSim {
    fn a_matrix(s: &[f64], a: &[f64]) -> [f64; 6] {
        [DT * s[1], 0.0, 0.0, 0.0, DT * s[0], DT * a[0]]
    }
}

impl Simulator for LinearSim {
    fn name(&self) -> &'static str {
        "linear-test"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn param_names(&self) -> &[&'static str] {
        &["k0", "k1", "gain"]
    }
    fn params(&self) -> &[f64] {
        &self.params
    }
    fn angle_dims(&self) -> &[usize] {
        &[]
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-1.0], vec![1.0])
    }
    fn step(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
    ) -> gprl_models::Result<()> {
        self.step_jacobians(theta, s, a, next, &mut [], &mut [], &mut [])
    }
    fn step_jacobians(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
        d_theta: &mut [f64],
        _d_state: &mut [f64],
        _d_action: &mut [f64],
    ) -> gprl_models::Result<()> {
        let m = Self::a_matrix(s, a);
        for i in 0..2 {
            next[i] = s[i] + (0..3).map(|j| m[i * 3 + j] * theta[j]).sum::<f64>();
        }
        if !d_theta.is_empty() {
            d_theta.copy_from_slice(&m);
        }
        Ok(())
    }
}

/// A damped pendulum, `θ = (length l, damping b)`, unit mass, semi-implicit Euler:
/// `ω' = ω + dt (−(g/l) sin q − b ω + u / l²)`, `q' = q + dt ω'`.
struct PendulumSim {
    params: Vec<f64>,
    name: &'static str,
}

const G: f64 = 9.81;

impl Simulator for PendulumSim {
    fn name(&self) -> &'static str {
        self.name
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn param_names(&self) -> &[&'static str] {
        &["length", "damping"]
    }
    fn params(&self) -> &[f64] {
        &self.params
    }
    fn angle_dims(&self) -> &[usize] {
        &[0]
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-2.0], vec![2.0])
    }
    fn step(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
    ) -> gprl_models::Result<()> {
        self.step_jacobians(theta, s, a, next, &mut [], &mut [], &mut [])
    }
    fn step_jacobians(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
        d_theta: &mut [f64],
        _d_state: &mut [f64],
        _d_action: &mut [f64],
    ) -> gprl_models::Result<()> {
        let (l, b) = (theta[0], theta[1]);
        let (q, w, u) = (s[0], s[1], a[0]);
        let acc = -(G / l) * q.sin() - b * w + u / (l * l);
        let w1 = w + DT * acc;
        next[0] = q + DT * w1;
        next[1] = w1;
        if !d_theta.is_empty() {
            let dw_dl = DT * ((G / (l * l)) * q.sin() - 2.0 * u / (l * l * l));
            let dw_db = -DT * w;
            d_theta.copy_from_slice(&[DT * dw_dl, DT * dw_db, dw_dl, dw_db]);
        }
        Ok(())
    }
}

fn linear_sim() -> Arc<dyn Simulator> {
    Arc::new(LinearSim {
        params: vec![1.0, -0.5, 2.0],
    })
}

fn pendulum(name: &'static str) -> Arc<dyn Simulator> {
    Arc::new(PendulumSim {
        params: vec![1.0, 0.1],
        name,
    })
}

/// `n` transitions of `sim` at `theta` from random states, with Gaussian noise of std `noise`;
/// the observed next angle is wrapped (so fits must wrap residuals).
fn generate(sim: &dyn Simulator, theta: &[f64], n: usize, noise: f64, seed: u64) -> Transitions {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Transitions::new(sim.state_dim(), sim.action_dim());
    for _ in 0..n {
        let s = [rng.random_range(-3.0..3.0), rng.random_range(-2.0..2.0)];
        let a = [rng.random_range(-1.0..1.0)];
        let mut next = [0.0; 2];
        sim.step(theta, &s, &a, &mut next).unwrap();
        for v in next.iter_mut() {
            *v += noise * rng.sample::<f64, _>(StandardNormal);
        }
        for &d in sim.angle_dims() {
            next[d] = wrap_angle(next[d]);
        }
        t.push(&s, &a, &next).unwrap();
    }
    t
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

fn assert_all_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            close(*g, *w, tol),
            "{what}[{i}]: {g} vs {w} (tol {tol})\n{got:?}\n{want:?}"
        );
    }
}

/// Inverse of a small SPD matrix by Gauss-Jordan (test-side, independent of the crate).
fn inverse(a: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut inv: Vec<f64> = (0..n * n)
        .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
        .collect();
    for c in 0..n {
        let piv = m[c * n + c];
        for j in 0..n {
            m[c * n + j] /= piv;
            inv[c * n + j] /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = m[r * n + c];
                for j in 0..n {
                    m[r * n + j] -= f * m[c * n + j];
                    inv[r * n + j] -= f * inv[c * n + j];
                }
            }
        }
    }
    inv
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(7)
}

fn linear_config(noise: Vec<f64>) -> Sim2GpConfig {
    Sim2GpConfig {
        prior_mean: Some(vec![0.5, 0.0, 1.0]),
        prior_scale: PriorScale::Std(vec![0.7, 0.4, 1.5]),
        parameterisation: Parameterisation::Linear,
        noise: NoiseModel::Fixed(noise),
        ..Sim2GpConfig::default()
    }
}

#[test]
fn laplace_posterior_is_the_closed_form_linear_gaussian_posterior() {
    let sim = linear_sim();
    let truth = [1.3, -0.8, 2.5];
    let data = generate(&*sim, &truth, 40, 0.05, 1);
    let noise = vec![0.01, 0.02];
    let cfg = linear_config(noise.clone());
    let mut model = Sim2Gp::new(sim.clone(), cfg).unwrap();
    model.fit(&data, &mut rng()).unwrap();
    let post = model.posterior().unwrap();

    // closed form: H = Σ AᵀΛA + P₀, μ = H⁻¹ (Σ AᵀΛ(s' − s) + P₀ θ₀)
    let p0 = [1.0 / 0.49, 1.0 / 0.16, 1.0 / 2.25];
    let theta0 = [0.5, 0.0, 1.0];
    let mut h = vec![0.0; 9];
    let mut b = [0.0; 3];
    for i in 0..data.len() {
        let (s, a, n) = data.row(i);
        let m = LinearSim::a_matrix(s, a);
        for d in 0..2 {
            let y = n[d] - s[d];
            for j in 0..3 {
                b[j] += m[d * 3 + j] * y / noise[d];
                for k in 0..3 {
                    h[j * 3 + k] += m[d * 3 + j] * m[d * 3 + k] / noise[d];
                }
            }
        }
    }
    for j in 0..3 {
        h[j * 3 + j] += p0[j];
        b[j] += p0[j] * theta0[j];
    }
    let cov = inverse(&h, 3);
    let mean: Vec<f64> = (0..3)
        .map(|j| (0..3).map(|k| cov[j * 3 + k] * b[k]).sum())
        .collect();
    assert_all_close(&post.phi_map, &mean, 1e-10, "MAP");
    assert_all_close(&post.theta_map, &mean, 1e-10, "θ_MAP");
    assert_all_close(&post.cov, &cov, 1e-10, "Σ");
    assert_eq!(post.noise_var, noise);

    // predictive covariance A Σ Aᵀ + σ² at a test point
    let (s, a) = ([0.3, -1.1], [0.6]);
    let (mut mu, mut c) = ([0.0; 2], [0.0; 4]);
    model.predict(&s, &a, &mut mu, &mut c).unwrap();
    let m = LinearSim::a_matrix(&s, &a);
    for r in 0..2 {
        let want_mu = s[r] + (0..3).map(|j| m[r * 3 + j] * mean[j]).sum::<f64>();
        assert!(close(mu[r], want_mu, 1e-10));
        for q in 0..2 {
            let mut v: f64 = 0.0;
            for j in 0..3 {
                for k in 0..3 {
                    v += m[r * 3 + j] * cov[j * 3 + k] * m[q * 3 + k];
                }
            }
            if r == q {
                v += noise[r];
            }
            assert!(
                close(c[r * 2 + q], v, 1e-10),
                "cov[{r},{q}] {} vs {v}",
                c[r * 2 + q]
            );
        }
    }
}

#[test]
fn gp_view_equals_weight_view() {
    for (sim, truth, cfg) in [
        (
            pendulum("pendulum-test"),
            vec![1.3, 0.25],
            Sim2GpConfig {
                noise: NoiseModel::Fixed(vec![1e-4, 4e-4]),
                ..Sim2GpConfig::default()
            },
        ),
        (
            linear_sim(),
            vec![1.3, -0.8, 2.5],
            linear_config(vec![0.01, 0.02]),
        ),
    ] {
        let data = generate(&*sim, &truth, 15, 0.01, 2);
        let mut model = Sim2Gp::new(sim.clone(), cfg).unwrap();
        model.fit(&data, &mut rng()).unwrap();
        let post = model.posterior().unwrap().clone();
        let view = model.gp_view(&data).unwrap();

        // the exact posterior of the linearised model is the Laplace posterior at the MAP
        let (wmean, wcov) = view.weight_posterior().unwrap();
        assert_all_close(&wmean, &post.phi_map, 1e-8, "weight-space mean");
        assert_all_close(&wcov, &post.cov, 1e-8, "weight-space Σ");

        let test = generate(&*sim, &truth, 6, 0.0, 3);
        let k = test.len();
        let (mut m1, mut c1) = (vec![0.0; 2 * k], vec![0.0; 4 * k]);
        let (mut m2, mut c2) = (vec![0.0; 2 * k], vec![0.0; 4 * k]);
        model
            .predict(&test.states, &test.actions, &mut m1, &mut c1)
            .unwrap();
        view.predict(&test.states, &test.actions, &mut m2, &mut c2)
            .unwrap();
        assert_all_close(&m2, &m1, 1e-8, "predictive mean");
        assert_all_close(&c2, &c1, 1e-8, "predictive cov");

        // the kernel is J Σ₀ J'ᵀ: symmetric blocks, the diagonal of the kernel matrix
        let kb = view
            .kernel(
                &test.states[..2],
                &test.actions[..1],
                &test.states[2..4],
                &test.actions[1..2],
            )
            .unwrap();
        let kt = view
            .kernel(
                &test.states[2..4],
                &test.actions[1..2],
                &test.states[..2],
                &test.actions[..1],
            )
            .unwrap();
        for r in 0..2 {
            for c in 0..2 {
                assert!(close(kb[r * 2 + c], kt[c * 2 + r], 1e-14));
            }
        }
    }
}

#[test]
fn map_recovers_the_true_parameters_of_the_pendulum() {
    let sim = pendulum("pendulum-test");
    let truth = [1.3, 0.25];
    // noiseless: exact recovery; the residual noise estimate drops to the floor
    let data = generate(&*sim, &truth, 50, 0.0, 4);
    let mut model = Sim2Gp::new(sim.clone(), Sim2GpConfig::default()).unwrap();
    let summary = model.fit(&data, &mut rng()).unwrap();
    assert!(summary.iterations >= 1 && summary.objective.is_finite());
    let theta = model.theta_map().unwrap();
    assert!(
        close(theta[0], truth[0], 1e-6) && close(theta[1], truth[1], 1e-6),
        "{theta:?}"
    );
    assert!(
        model.noise_var().iter().all(|&v| v < 1e-12 + 1e-8),
        "{:?}",
        model.noise_var()
    );
    // log-parameterised: θ > 0 and ∂/∂φ = ∂/∂θ · θ
    assert_eq!(model.prior().log, vec![true, true]);

    // noisy: within a few posterior standard deviations; the noise is estimated
    let sd = 0.01;
    let data = generate(&*sim, &truth, 200, sd, 5);
    let mut model = Sim2Gp::new(sim.clone(), Sim2GpConfig::default()).unwrap();
    model.fit(&data, &mut rng()).unwrap();
    let post = model.posterior().unwrap();
    for (i, t) in truth.iter().enumerate() {
        let phi_sd = post.cov[i * 2 + i].sqrt();
        let z = (post.phi_map[i] - t.ln()) / phi_sd;
        assert!(z.abs() < 5.0, "param {i}: θ {:?}, z {z}", post.theta_map);
    }
    for v in model.noise_var() {
        assert!((v / (sd * sd) - 1.0).abs() < 0.3, "σ² {v}");
    }
    // and predicts better than the nominal simulator
    let test = generate(&*sim, &truth, 20, 0.0, 6);
    let (mut mu, mut cov) = (vec![0.0; 40], vec![0.0; 80]);
    model
        .predict(&test.states, &test.actions, &mut mu, &mut cov)
        .unwrap();
    let mut nominal = Nominal::new(sim.clone());
    nominal.fit(&data, &mut rng()).unwrap();
    let (mut mn, mut cn) = (vec![0.0; 40], vec![0.0; 80]);
    nominal
        .predict(&test.states, &test.actions, &mut mn, &mut cn)
        .unwrap();
    let err = |m: &[f64]| -> f64 {
        (0..20)
            .map(|i| {
                let dq = wrap_angle(test.next[2 * i] - m[2 * i]);
                let dw = test.next[2 * i + 1] - m[2 * i + 1];
                dq * dq + dw * dw
            })
            .sum()
    };
    assert!(
        err(&mu) < 0.1 * err(&mn),
        "sim2gp {} vs nominal {}",
        err(&mu),
        err(&mn)
    );
}

#[test]
fn samples_are_consistent_functions_centred_on_the_map() {
    let sim = pendulum("pendulum-test");
    let data = generate(&*sim, &[1.3, 0.25], 8, 0.05, 7);
    let cfg = Sim2GpConfig {
        noise: NoiseModel::Fixed(vec![0.0025]),
        ..Sim2GpConfig::default()
    };
    let mut model = Sim2Gp::new(sim.clone(), cfg).unwrap();
    assert!(matches!(
        model.sample(&mut rng()),
        Err(ModelError::NotFitted { .. })
    ));
    model.fit(&data, &mut rng()).unwrap();
    let (s, a) = ([0.4, -0.7, 2.0, 1.0], [0.3, -0.5]);
    let mut r = rng();
    for kind in [SampleKind::Nonlinear, SampleKind::Linearised] {
        let f = model.sample_kind(kind, &mut r).unwrap();
        let (mut n1, mut n2, mut rw) = ([0.0; 4], [0.0; 4], [0.0; 2]);
        StateModel::predict(&f, &s, &a, &mut n1, &mut rw).unwrap();
        StateModel::predict(&f, &s, &a, &mut n2, &mut rw).unwrap();
        assert_eq!(n1, n2, "{kind:?}: the same function on every call");
        let g = model.sample_kind(kind, &mut r).unwrap();
        StateModel::predict(&g, &s, &a, &mut n2, &mut rw).unwrap();
        assert_ne!(n1, n2, "{kind:?}: another draw, another function");
        // a row's prediction does not depend on the batch
        let mut one = [0.0; 2];
        StateModel::predict(&f, &s[2..], &a[1..], &mut one, &mut rw[..1]).unwrap();
        assert_eq!(one, n1[2..]);
    }
    // the same seed gives the same sample; the boxed sample is the configured (nonlinear) kind
    let b1 = model.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let b2 = model.sample(&mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let (mut n1, mut n2, mut rw) = ([0.0; 4], [0.0; 4], [0.0; 2]);
    b1.predict(&s, &a, &mut n1, &mut rw).unwrap();
    b2.predict(&s, &a, &mut n2, &mut rw).unwrap();
    assert_eq!(n1, n2);

    // linearised samples: mean ≈ the predictive mean, covariance ≈ J Σ Jᵀ
    let (mut mu, mut cov) = ([0.0; 4], [0.0; 8]);
    model.predict(&s, &a, &mut mu, &mut cov).unwrap();
    let draws = 4000;
    let mut sum = [0.0; 4];
    let mut sq = [0.0; 4];
    let mut mean_nl = [0.0; 4];
    for _ in 0..draws {
        let f = model.sample_kind(SampleKind::Linearised, &mut r).unwrap();
        let mut n = [0.0; 4];
        StateModel::predict(&f, &s, &a, &mut n, &mut rw).unwrap();
        for k in 0..4 {
            sum[k] += n[k];
            sq[k] += (n[k] - mu[k]) * (n[k] - mu[k]);
        }
        let f = model.sample_kind(SampleKind::Nonlinear, &mut r).unwrap();
        StateModel::predict(&f, &s, &a, &mut n, &mut rw).unwrap();
        for k in 0..4 {
            mean_nl[k] += n[k] / draws as f64;
        }
    }
    let noise = model.noise_var();
    for k in 0..4 {
        let (pt, d) = (k / 2, k % 2);
        let var = cov[pt * 4 + d * 2 + d] - noise[d];
        let se = (var / draws as f64).sqrt();
        let m = sum[k] / draws as f64;
        assert!(
            (m - mu[k]).abs() < 4.0 * se + 1e-12,
            "linearised mean {k}: {m} vs {}",
            mu[k]
        );
        let v = sq[k] / draws as f64;
        assert!(
            (v / var - 1.0).abs() < 0.1,
            "linearised var {k}: {v} vs {var}"
        );
        assert!(
            (mean_nl[k] - mu[k]).abs() < 6.0 * se + 1e-3 * var.sqrt(),
            "nonlinear mean {k}"
        );
    }
    // the mean model is the simulator at θ_MAP
    let mm = model.mean_model().unwrap();
    let mut n = [0.0; 4];
    mm.predict(&s, &a, &mut n, &mut rw).unwrap();
    assert_all_close(&n, &mu, 1e-14, "mean model");
}

#[test]
fn bad_input_is_an_error() {
    let sim = pendulum("pendulum-test");
    let mut model = Sim2Gp::new(sim.clone(), Sim2GpConfig::default()).unwrap();
    let (mut m, mut c) = ([0.0; 2], [0.0; 4]);
    assert!(matches!(
        model.predict(&[0.0, 0.0], &[0.0], &mut m, &mut c),
        Err(ModelError::NotFitted { .. })
    ));
    let mut data = generate(&*sim, &[1.0, 0.1], 10, 0.01, 8);
    let mut bad = data.clone();
    bad.next[5] = f64::NAN;
    assert!(matches!(
        model.fit(&bad, &mut rng()),
        Err(ModelError::NonFinite { .. })
    ));
    let wrong = Transitions {
        state_dim: 3,
        action_dim: 1,
        states: vec![0.0; 6],
        actions: vec![0.0; 2],
        next: vec![0.0; 6],
    };
    assert!(matches!(
        model.fit(&wrong, &mut rng()),
        Err(ModelError::ShapeMismatch { .. })
    ));
    data.states.pop();
    assert!(model.fit(&data, &mut rng()).is_err());
    assert!(model.posterior().is_none());

    let data = generate(&*sim, &[1.0, 0.1], 10, 0.01, 8);
    model.fit(&data, &mut rng()).unwrap();
    assert!(matches!(
        model.predict(&[0.0, 0.0, 1.0], &[0.0], &mut m, &mut c),
        Err(ModelError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        model.predict(&[0.0, 0.0], &[0.0], &mut m, &mut c[..3]),
        Err(ModelError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        model.predict(&[0.0, f64::NAN], &[0.0], &mut m, &mut c),
        Err(ModelError::NonFinite { .. })
    ));
    let f = model.mean_model().unwrap();
    assert!(f
        .predict(&[0.0, 0.0, 1.0], &[0.0], &mut m, &mut [0.0])
        .is_err());

    // configurations out of range
    for cfg in [
        Sim2GpConfig {
            noise_floor: 0.0,
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            max_iters: 0,
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            prior_scale: PriorScale::Relative(-1.0),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            prior_scale: PriorScale::Std(vec![1.0]),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            prior_scale: PriorScale::Precision(vec![1.0, -1.0]),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            prior_mean: Some(vec![1.0, f64::NAN]),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            prior_mean: Some(vec![1.0, -0.1]),
            parameterisation: Parameterisation::Log,
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            noise: NoiseModel::Fixed(vec![1.0, 1.0, 1.0]),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            noise: NoiseModel::Fixed(vec![0.0]),
            ..Sim2GpConfig::default()
        },
        Sim2GpConfig {
            noise: NoiseModel::Residual {
                init: 1e-3,
                rounds: 0,
            },
            ..Sim2GpConfig::default()
        },
    ] {
        assert!(Sim2Gp::new(sim.clone(), cfg.clone()).is_err(), "{cfg:?}");
    }
    // the config round-trips through JSON, and fields may be left out
    let cfg = linear_config(vec![0.1, 0.2]);
    let back: Sim2GpConfig = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
    let partial: Sim2GpConfig = serde_json::from_str(r#"{"max_iters": 5}"#).unwrap();
    assert_eq!(partial.max_iters, 5);
    assert_eq!(partial.prior_scale, PriorScale::Relative(0.5));
}

#[test]
fn a_flat_prior_on_an_unidentified_parameter_is_not_positive_definite() {
    let sim = linear_sim();
    let mut data = generate(&*sim, &[1.3, -0.8, 2.5], 20, 0.01, 9);
    let cfg = Sim2GpConfig {
        prior_scale: PriorScale::Precision(vec![0.0; 3]),
        ..linear_config(vec![1e-4, 1e-4])
    };
    // identified (actions vary): a flat prior is fine, and the MAP is least squares
    let mut model = Sim2Gp::new(sim.clone(), cfg.clone()).unwrap();
    model.fit(&data, &mut rng()).unwrap();
    assert!(model.gp_view(&data).is_err(), "a flat prior has no GP view");
    // the gain is not identified without actions
    data.actions.iter_mut().for_each(|a| *a = 0.0);
    let mut model = Sim2Gp::new(sim.clone(), cfg).unwrap();
    match model.fit(&data, &mut rng()) {
        Err(ModelError::NotPositiveDefinite { what, .. }) => assert!(what.contains("Laplace")),
        other => panic!("expected NotPositiveDefinite, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn effective_dimension_is_bounded_and_matches_the_dense_trace() {
    let sim = pendulum("pendulum-test");
    let data = generate(&*sim, &[1.3, 0.25], 12, 0.01, 10);
    let sigma2 = 1e-3;
    let cfg = Sim2GpConfig {
        noise: NoiseModel::Fixed(vec![sigma2]),
        ..Sim2GpConfig::default()
    };
    let mut model = Sim2Gp::new(sim.clone(), cfg).unwrap();
    model.fit(&data, &mut rng()).unwrap();
    let d = model.effective_dim(&data).unwrap();
    assert!(d > 0.0 && d <= 2.0 + 1e-12, "d̃ = {d}");
    let view = model.gp_view(&data).unwrap();
    let c = view.kernel_matrix(&data.states, &data.actions).unwrap();
    let dense = effective_dim_dense(&c, 2 * data.len(), sigma2).unwrap();
    assert!((d - dense).abs() < 1e-9, "{d} vs {dense}");
    // more data: d̃ grows towards d_θ = 2
    let big = generate(&*sim, &[1.3, 0.25], 400, 0.01, 11);
    let d_big = model.effective_dim(&big).unwrap();
    assert!(d_big > d && d_big <= 2.0, "{d_big}");
    assert!(model.effective_dim(&Transitions::new(2, 1)).unwrap().abs() < 1e-12);
}

#[test]
fn model_files_round_trip_and_refuse_another_simulator() {
    let sim = pendulum("pendulum-test");
    let data = generate(&*sim, &[1.3, 0.25], 30, 0.01, 12);
    let mut model = Sim2Gp::new(sim.clone(), Sim2GpConfig::default()).unwrap();
    model.fit(&data, &mut rng()).unwrap();
    let dir = std::env::temp_dir().join(format!("gprl-sim2gp-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    model.save(&path).unwrap();
    let back = Sim2Gp::load(sim.clone(), &path).unwrap();
    assert_eq!(back.posterior(), model.posterior());
    assert_eq!(back.prior(), model.prior());
    let (s, a) = ([0.2, 0.1], [0.5]);
    let (mut m1, mut c1, mut m2, mut c2) = ([0.0; 2], [0.0; 4], [0.0; 2], [0.0; 4]);
    model.predict(&s, &a, &mut m1, &mut c1).unwrap();
    back.predict(&s, &a, &mut m2, &mut c2).unwrap();
    assert_eq!((m1, c1), (m2, c2));

    let other = pendulum("other-pendulum");
    match Sim2Gp::load(other, &path) {
        Err(ModelError::WrongEnvironment { expected, found }) => {
            assert_eq!(
                (expected.as_str(), found.as_str()),
                ("other-pendulum", "pendulum-test")
            );
        }
        r => panic!("expected WrongEnvironment, got {:?}", r.map(|_| ())),
    }
    assert!(matches!(
        Sim2Gp::from_json(sim.clone(), "{\"format\": 3}"),
        Err(ModelError::Json(_))
    ));
    assert!(Sim2Gp::load(sim.clone(), &dir.join("missing.json")).is_err());
    // an unfitted model saves and loads too
    let fresh = Sim2Gp::new(sim.clone(), Sim2GpConfig::default()).unwrap();
    let back = Sim2Gp::from_json(sim, &fresh.to_json().unwrap()).unwrap();
    assert!(back.posterior().is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_nominal_model_is_the_simulator_with_residual_noise() {
    let sim = pendulum("pendulum-test");
    let data = generate(&*sim, &[1.3, 0.25], 30, 0.0, 13);
    let mut model = Nominal::new(sim.clone());
    let (mut m, mut c) = ([0.0; 2], [0.0; 4]);
    assert!(model.predict(&[0.0, 0.0], &[0.0], &mut m, &mut c).is_err());
    model.fit(&data, &mut rng()).unwrap();
    let noise = model.noise_var();
    // the residual variance of the wrong parameters, angles wrapped
    let mut want = [0.0; 2];
    for i in 0..data.len() {
        let (s, a, n) = data.row(i);
        let mut f = [0.0; 2];
        sim.step(&[1.0, 0.1], s, a, &mut f).unwrap();
        want[0] += wrap_angle(n[0] - f[0]).powi(2) / data.len() as f64;
        want[1] += (n[1] - f[1]).powi(2) / data.len() as f64;
    }
    assert_all_close(&noise, &want, 1e-12, "nominal noise");
    let (s, a) = ([0.2, 0.1], [0.5]);
    model.predict(&s, &a, &mut m, &mut c).unwrap();
    let mut f = [0.0; 2];
    sim.step(&[1.0, 0.1], &s, &a, &mut f).unwrap();
    assert_eq!(m, f);
    assert_eq!(c, [noise[0], 0.0, 0.0, noise[1]]);
    let smp = model.sample(&mut rng()).unwrap();
    let mut n = [0.0; 2];
    smp.predict(&s, &a, &mut n, &mut [0.0]).unwrap();
    assert_eq!(n, f);
    assert_eq!(model.effective_dim(&data).unwrap(), 0.0);
    assert_eq!(model.name(), "nominal");
}

#[test]
fn the_test_pendulum_jacobians_match_finite_differences() {
    let sim = pendulum("pendulum-test");
    let (theta, s, a) = ([1.2, 0.3], [0.7, -1.3], [0.4]);
    let (mut next, mut j) = ([0.0; 2], [0.0; 4]);
    sim.step_jacobians(&theta, &s, &a, &mut next, &mut j, &mut [], &mut [])
        .unwrap();
    let h = 1e-6;
    for p in 0..2 {
        let (mut tp, mut tm) = (theta, theta);
        tp[p] += h;
        tm[p] -= h;
        let (mut np, mut nm) = ([0.0; 2], [0.0; 2]);
        sim.step(&tp, &s, &a, &mut np).unwrap();
        sim.step(&tm, &s, &a, &mut nm).unwrap();
        for d in 0..2 {
            let fd = (np[d] - nm[d]) / (2.0 * h);
            assert!(
                (fd - j[d * 2 + p]).abs() < 1e-8,
                "∂f_{d}/∂θ_{p}: {fd} vs {}",
                j[d * 2 + p]
            );
        }
    }
}
