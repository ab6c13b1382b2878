//! CSIL's stationary heteroscedastic head (`hetstattri`) against central finite differences
//! (f64): the triangle wave, the features, the mean and the heteroscedastic std, with respect to
//! every parameter and the input, and the faithful (stop-gradient) variant of the std's pass.

#![allow(clippy::needless_range_loop)]

use gprl_nn::stationary::triangle;
use gprl_nn::{StationaryCache, StationaryHead, StationaryShape};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: f64 = 1e-6;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / 1f64.max(a.abs()).max(b.abs())
}

#[test]
fn triangle_wave_is_the_references() {
    // tri(0) = 0, slope +1.1107; period 2π; tri(π/2) = 1.1107 π/2; tri(π) = 0 with slope −1.1107.
    let (t0, s0) = triangle(0.0);
    assert_eq!((t0, s0), (0.0, 1.1107207345));
    assert!(
        (triangle(std::f64::consts::FRAC_PI_2).0 - 1.1107207345 * std::f64::consts::FRAC_PI_2)
            .abs()
            < 1e-12
    );
    assert!(triangle(std::f64::consts::PI - 1e-9).0.abs() < 1e-8);
    assert_eq!(triangle(std::f64::consts::PI + 0.1).1, -1.1107207345);
    // the branchless floor inside is libm's floor: the same bits as the textbook formula
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pi = std::f64::consts::PI;
    for i in 0..20000 {
        let x: f64 = match i % 4 {
            0 => rng.random_range(-10.0..10.0),
            1 => rng.random_range(-1e6..1e6),
            2 => (rng.random_range(-50i64..50) as f64 - 0.5) * pi, // at the kinks
            _ => rng.random_range(-1e-3..1e-3),
        };
        let n = (x / pi + 0.5).floor();
        let sign = if (n as i64).rem_euclid(2) == 0 {
            1.0
        } else {
            -1.0
        };
        let want = (1.1107207345 * (x - pi * n) * sign, 1.1107207345 * sign);
        assert_eq!(triangle(x), want, "x = {x}");
    }
    for x in [-7.3, -1.0, 0.4, 2.9, 11.0] {
        let fd = (triangle(x + H).0 - triangle(x - H).0) / (2.0 * H);
        assert!((fd - triangle(x).1).abs() < 1e-6, "{x}");
        assert!((triangle(x + 2.0 * std::f64::consts::PI).0 - triangle(x).0).abs() < 1e-9);
    }
}

fn head(rng: &mut ChaCha8Rng) -> StationaryHead<f64> {
    let shape = StationaryShape {
        inputs: 3,
        features: 8,
        actions: 2,
    };
    let mut h = StationaryHead::<f64>::new(shape, rng).unwrap();
    // Move away from the init (ℓ = −5 makes the features almost constant, W_μ = 0, L = I), keeping
    // L lower triangular.
    let n = h.num_params();
    let l0 = n - 2 * 64;
    for (i, p) in h.params.iter_mut().enumerate() {
        if i >= l0 {
            let r = (i - l0) % 64 / 8;
            let c = (i - l0) % 8;
            if c > r {
                continue;
            }
        }
        *p += rng.random_range(-0.5..0.5);
    }
    // log-lengthscales near 0 so that z spans several periods
    for i in 12..15 {
        h.params[i] = rng.random_range(-0.3..0.3);
    }
    h
}

/// `L = Σ (wm ⊙ μ + ws ⊙ σ)` for fixed random weights.
fn loss(h: &StationaryHead<f64>, x: &[f64], wm: &[f64], ws: &[f64]) -> f64 {
    let mut c = StationaryCache::default();
    h.forward(x, x.len() / 3, &mut c).unwrap();
    c.mean.iter().zip(wm).map(|(a, b)| a * b).sum::<f64>()
        + c.std.iter().zip(ws).map(|(a, b)| a * b).sum::<f64>()
}

#[test]
fn head_gradients_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let h = head(&mut rng);
    let batch = 4;
    let x: Vec<f64> = (0..batch * 3)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let wm: Vec<f64> = (0..batch * 2)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let ws: Vec<f64> = (0..batch * 2)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut c = StationaryCache::default();
    h.forward(&x, batch, &mut c).unwrap();
    // std in (0, √0.75)
    assert!(c.std.iter().all(|s| *s > 0.0 && *s < 0.75f64.sqrt()));
    let mut g = vec![0.0; h.num_params()];
    let mut gx = vec![0.0; x.len()];
    h.backward(&mut c, &wm, &ws, true, &mut g, &mut gx).unwrap();
    let mut checked = 0;
    for i in 0..h.num_params() {
        let n = h.num_params();
        let upper = i >= n - 128 && {
            let r = (i - (n - 128)) % 64 / 8;
            let c = (i - (n - 128)) % 8;
            c > r
        };
        if upper {
            assert_eq!(g[i], 0.0, "the strict upper triangle of L gets no gradient");
            // and a head whose L is not lower triangular is refused
            let mut hu = h.clone();
            hu.params[i] = 0.5;
            let mut c = StationaryCache::default();
            let err = hu.forward(&x, batch, &mut c).unwrap_err().to_string();
            assert!(err.contains("lower triangular"), "{err}");
            continue;
        }
        let mut hp = h.clone();
        hp.params[i] += H;
        let mut hm = h.clone();
        hm.params[i] -= H;
        let fd = (loss(&hp, &x, &wm, &ws) - loss(&hm, &x, &wm, &ws)) / (2.0 * H);
        assert!(rel(fd, g[i]) < 1e-6, "param {i}: fd {fd} vs {}", g[i]);
        checked += 1;
    }
    assert!(checked > 100);
    for i in 0..x.len() {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += H;
        xm[i] -= H;
        let fd = (loss(&h, &xp, &wm, &ws) - loss(&h, &xm, &wm, &ws)) / (2.0 * H);
        assert!(rel(fd, gx[i]) < 1e-6, "input {i}: fd {fd} vs {}", gx[i]);
    }
    // Faithful: the std's cotangent reaches L only, so with wm = 0 the features' parameters and
    // the input get nothing, and L's gradient is unchanged.
    let zero = vec![0.0; wm.len()];
    let mut g2 = vec![0.0; h.num_params()];
    let mut gx2 = vec![0.0; x.len()];
    h.forward(&x, batch, &mut c).unwrap();
    h.backward(&mut c, &zero, &ws, false, &mut g2, &mut gx2)
        .unwrap();
    let n = h.num_params();
    assert!(g2[..n - 128].iter().all(|v| *v == 0.0));
    assert!(gx2.iter().all(|v| *v == 0.0));
    let mut g3 = vec![0.0; n];
    h.backward(&mut c, &zero, &ws, true, &mut g3, &mut gx2)
        .unwrap();
    for i in n - 128..n {
        assert!((g2[i] - g3[i]).abs() < 1e-15);
    }
}

#[test]
fn the_init_is_the_references_and_bad_shapes_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let shape = StationaryShape {
        inputs: 2,
        features: 4,
        actions: 1,
    };
    let h = StationaryHead::<f64>::new(shape, &mut rng).unwrap();
    let mut c = StationaryCache::default();
    h.forward(&[0.3, -0.2], 1, &mut c).unwrap();
    assert_eq!(c.mean, vec![0.0]);
    // L = I: ‖φ‖² = Σ tri(z ± π/4)² / F with z ≈ 0: tri(±π/4)² = (1.1107 π/4)² each.
    let t = 1.1107207345 * std::f64::consts::FRAC_PI_4;
    let want = 0.75f64.sqrt() * (1e-5 + t * t).sqrt().tanh();
    assert!((c.std[0] - want).abs() < 1e-3, "{} vs {want}", c.std[0]);
    assert!(StationaryHead::<f64>::new(
        StationaryShape {
            inputs: 2,
            features: 3,
            actions: 1
        },
        &mut rng
    )
    .is_err());
    assert!(h.forward(&[0.3], 1, &mut c).is_err());
}
