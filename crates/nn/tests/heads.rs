//! The policy heads against central finite differences (f64) and against closed forms: the
//! tanh-squashed Gaussian's reparameterised draw and its likelihood of given actions, and gSDE's
//! draw, each with its reverse pass.

#![allow(clippy::needless_range_loop)] // index loops read closest to the finite differences

use gprl_nn::{SdeSample, SquashedSample, StateDependentNoise, TanhGaussian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const H: f64 = 1e-6;

fn normals(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.sample(StandardNormal)).collect()
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// `|a − b| / max(1, |a|, |b|)`.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / 1f64.max(a.abs()).max(b.abs())
}

/// Central difference of `f` along coordinate `i` of `x`.
fn fd(x: &[f64], i: usize, f: &dyn Fn(&[f64]) -> f64) -> f64 {
    let (mut p, mut m) = (x.to_vec(), x.to_vec());
    p[i] += H;
    m[i] -= H;
    (f(&p) - f(&m)) / (2.0 * H)
}

struct Gauss {
    mean: Vec<f64>,
    log_std: Vec<f64>,
    noise: Vec<f64>,
    ca: Vec<f64>,
    cp: Vec<f64>,
}

const B: usize = 5;
const D: usize = 3;

fn gauss(seed: u64) -> Gauss {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut log_std = uniform(&mut rng, B * D, -2.0, 1.0);
    // Two entries outside the clamp [−20, 2]: their gradient must be 0.
    log_std[1] = 2.7;
    log_std[5] = -21.0;
    Gauss {
        mean: uniform(&mut rng, B * D, -1.5, 1.5),
        log_std,
        noise: normals(&mut rng, B * D),
        ca: uniform(&mut rng, B * D, -1.0, 1.0),
        cp: uniform(&mut rng, B, -1.0, 1.0),
    }
}

/// `Σ ca ⊙ a + Σ cp ⊙ log π` of a draw.
fn draw_objective(head: &TanhGaussian, g: &Gauss, mean: &[f64], log_std: &[f64]) -> f64 {
    let mut s = SquashedSample::default();
    head.sample(mean, log_std, &g.noise, D, &mut s).unwrap();
    let a: f64 = s.actions.iter().zip(&g.ca).map(|(x, c)| x * c).sum();
    let p: f64 = s.log_prob.iter().zip(&g.cp).map(|(x, c)| x * c).sum();
    a + p
}

#[test]
fn tanh_gaussian_draw_gradients_match_finite_differences() {
    let head = TanhGaussian::SB3;
    for seed in 0..4 {
        let g = gauss(seed);
        let mut s = SquashedSample::default();
        head.sample(&g.mean, &g.log_std, &g.noise, D, &mut s)
            .unwrap();
        let (mut dm, mut dl) = (vec![0.0; B * D], vec![0.0; B * D]);
        head.sample_backward(&s, &g.ca, &g.cp, &mut dm, &mut dl)
            .unwrap();
        for i in 0..B * D {
            let fm = fd(&g.mean, i, &|m| draw_objective(&head, &g, m, &g.log_std));
            let fl = fd(&g.log_std, i, &|l| draw_objective(&head, &g, &g.mean, l));
            assert!(
                rel(fm, dm[i]) < 1e-6,
                "seed {seed} mean {i}: fd {fm} vs {}",
                dm[i]
            );
            assert!(
                rel(fl, dl[i]) < 1e-6,
                "seed {seed} log_std {i}: fd {fl} vs {}",
                dl[i]
            );
        }
        assert_eq!(
            (dl[1], dl[5]),
            (0.0, 0.0),
            "clamped log-stds pass no gradient"
        );
    }
}

#[test]
fn tanh_gaussian_likelihood_gradients_match_finite_differences() {
    let head = TanhGaussian::SB3;
    for seed in 0..4 {
        let g = gauss(seed + 10);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let actions = uniform(&mut rng, B * D, -0.99, 0.99);
        // Row by row: row 1 holds σ = e^−20 and |log π| ~ 1e17, too large for differences of
        // its other entries; its clamped entry is checked to pass no gradient instead.
        let lp = |m: &[f64], l: &[f64], row: usize| {
            let mut out = vec![0.0; B];
            head.log_prob(m, l, &actions, D, &mut out, None).unwrap();
            g.cp[row] * out[row]
        };
        let mut out = vec![0.0; B];
        let (mut dm, mut dl) = (vec![0.0; B * D], vec![0.0; B * D]);
        head.log_prob(
            &g.mean,
            &g.log_std,
            &actions,
            D,
            &mut out,
            Some((&mut dm, &mut dl)),
        )
        .unwrap();
        assert_eq!(dl[5], 0.0);
        for i in (0..B * D).filter(|i| i / D != 1) {
            let row = i / D;
            let fm = fd(&g.mean, i, &|m| lp(m, &g.log_std, row));
            let fl = fd(&g.log_std, i, &|l| lp(&g.mean, l, row));
            assert!(
                rel(fm, g.cp[row] * dm[i]) < 1e-6,
                "mean {i}: {fm} vs {}",
                dm[i]
            );
            assert!(
                rel(fl, g.cp[row] * dl[i]) < 1e-6,
                "log_std {i}: {fl} vs {}",
                dl[i]
            );
        }
    }
}

/// The likelihood of a draw's own actions is the draw's log π (the atanh inverts the tanh), and
/// for one dimension with ϵ = 0 the density integrates to 1 over (−1, 1).
#[test]
fn tanh_gaussian_likelihood_is_a_normalised_density_consistent_with_the_draw() {
    let head = TanhGaussian::SB3;
    let g = gauss(3);
    let mut s = SquashedSample::default();
    head.sample(&g.mean, &g.log_std, &g.noise, D, &mut s)
        .unwrap();
    let mut lp = vec![0.0; B];
    head.log_prob(&g.mean, &g.log_std, &s.actions, D, &mut lp, None)
        .unwrap();
    for b in 0..B {
        assert!(
            rel(lp[b], s.log_prob[b]) < 1e-8,
            "{b}: {} vs {}",
            lp[b],
            s.log_prob[b]
        );
    }
    let exact = TanhGaussian {
        epsilon: 0.0,
        ..TanhGaussian::SB3
    };
    for (mu, ls) in [(0.0, 0.0), (0.7, -0.5), (-1.2, 0.3)] {
        // Midpoint rule in u = atanh(a) space is exact-ish; integrate in a directly instead to
        // exercise the correction: ∫ p(a) da over (−1, 1).
        let n = 200_000;
        let mut total = 0.0;
        for i in 0..n {
            let a = -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
            let mut out = [0.0];
            exact
                .log_prob(&[mu], &[ls], &[a], 1, &mut out, None)
                .unwrap();
            total += out[0].exp() * 2.0 / n as f64;
        }
        assert!((total - 1.0).abs() < 2e-3, "mu {mu} ls {ls}: ∫p = {total}");
    }
    // mode = tanh(mean)
    let mut m = vec![0.0; B * D];
    TanhGaussian::mode(&g.mean, &mut m).unwrap();
    assert_eq!(m[4], g.mean[4].tanh());
}

struct Sde {
    latent: Vec<f64>,
    mean: Vec<f64>,
    log_std: Vec<f64>,
    noise: Vec<f64>,
    ca: Vec<f64>,
    cp: Vec<f64>,
}

const K: usize = 4;

fn sde(seed: u64) -> Sde {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut mean = uniform(&mut rng, B * D, -1.5, 1.5);
    mean[2] = 2.4; // outside the mean clip: no gradient
    Sde {
        // post-ReLU features: non-negative
        latent: uniform(&mut rng, B * K, 0.0, 1.5),
        mean,
        log_std: uniform(&mut rng, K * D, -1.5, 0.2),
        noise: normals(&mut rng, K * D),
        ca: uniform(&mut rng, B * D, -1.0, 1.0),
        cp: uniform(&mut rng, B, -1.0, 1.0),
    }
}

fn sde_objective(head: &StateDependentNoise, p: &Sde, z: &[f64], m: &[f64], l: &[f64]) -> f64 {
    let mut s = SdeSample::default();
    head.sample(z, m, l, &p.noise, D, &mut s).unwrap();
    let a: f64 = s.actions.iter().zip(&p.ca).map(|(x, c)| x * c).sum();
    let q: f64 = s.log_prob.iter().zip(&p.cp).map(|(x, c)| x * c).sum();
    a + q
}

#[test]
fn gsde_draw_gradients_match_finite_differences() {
    let head = StateDependentNoise::SB3;
    for seed in 0..4 {
        let p = sde(seed);
        let mut s = SdeSample::default();
        head.sample(&p.latent, &p.mean, &p.log_std, &p.noise, D, &mut s)
            .unwrap();
        let (mut dz, mut dm, mut dl) = (vec![0.0; B * K], vec![0.0; B * D], vec![0.0; K * D]);
        head.sample_backward(&s, &p.ca, &p.cp, &mut dz, &mut dm, &mut dl)
            .unwrap();
        for i in 0..B * K {
            let f = fd(&p.latent, i, &|z| {
                sde_objective(&head, &p, z, &p.mean, &p.log_std)
            });
            assert!(
                rel(f, dz[i]) < 1e-6,
                "seed {seed} latent {i}: fd {f} vs {}",
                dz[i]
            );
        }
        for i in 0..B * D {
            let f = fd(&p.mean, i, &|m| {
                sde_objective(&head, &p, &p.latent, m, &p.log_std)
            });
            assert!(
                rel(f, dm[i]) < 1e-6,
                "seed {seed} mean {i}: fd {f} vs {}",
                dm[i]
            );
        }
        assert_eq!(dm[2], 0.0, "a clipped mean passes no gradient");
        for i in 0..K * D {
            let f = fd(&p.log_std, i, &|l| {
                sde_objective(&head, &p, &p.latent, &p.mean, l)
            });
            assert!(
                rel(f, dl[i]) < 1e-6,
                "seed {seed} log_std {i}: fd {f} vs {}",
                dl[i]
            );
        }
    }
}

/// gSDE's behaviour action with the draw's noise matrix is the draw's action; its log π is the
/// Gaussian of variance `Σ_k z_k² σ_kj² + ϵ` at the pre-squash action, minus the correction.
#[test]
fn gsde_act_matches_the_draw_and_the_likelihood_is_the_closed_form() {
    let head = StateDependentNoise::SB3;
    let p = sde(7);
    let mut s = SdeSample::default();
    head.sample(&p.latent, &p.mean, &p.log_std, &p.noise, D, &mut s)
        .unwrap();
    let mut w = vec![0.0; K * D];
    StateDependentNoise::exploration_matrix(&p.log_std, &p.noise, &mut w).unwrap();
    let mut a = vec![0.0; B * D];
    head.act(&p.latent, &p.mean, &w, D, &mut a).unwrap();
    for i in 0..B * D {
        assert!((a[i] - s.actions[i]).abs() < 1e-14, "{i}");
    }
    for b in 0..B {
        let mut want = 0.0;
        for j in 0..D {
            let m = p.mean[b * D + j].clamp(-2.0, 2.0);
            let (mut var, mut n) = (1e-6, 0.0);
            for k in 0..K {
                let z = p.latent[b * K + k];
                var += z * z * (2.0 * p.log_std[k * D + j]).exp();
                n += z * w[k * D + j];
            }
            let x: f64 = m + n;
            want += -n * n / (2.0 * var) - 0.5 * var.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
            want -= (1.0 - x.tanh().powi(2) + 1e-6).ln();
        }
        assert!(
            rel(want, s.log_prob[b]) < 1e-8,
            "{b}: {want} vs {}",
            s.log_prob[b]
        );
    }
    assert!(head
        .sample(&p.latent[1..], &p.mean, &p.log_std, &p.noise, D, &mut s)
        .is_err());
}
