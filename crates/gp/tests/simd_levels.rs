//! The SVGP's fused loops (`svgp/unit.rs`, `svgp/sekernel.rs`) at every SIMD level this CPU has
//! (`gprl_gp::linalg::dispatch`): the ELBO, its gradient and predictions are bitwise equal to the
//! scalar path at `Scalar` and `Avx`, and within 1e-9 relative at `Avx2Fma` (whose `exp` fuses
//! multiply-adds).

use gprl_gp::linalg::dispatch::{supported_isas as levels, with_isa, Isa};
use gprl_gp::svgp::{InducingInit, Svgp, SvgpConfig};
use gprl_gp::GpModel;
use gprl_gp::Prediction;

/// Deterministic pseudo-random values in `[lo, hi)`.
fn noise(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn fused_svgp_kernels_at_every_level() {
    let (n, d) = (97, 3);
    let xv = noise(n * d, 40, -2.0, 2.0);
    let x = faer::Mat::from_fn(n, d, |i, j| xv[i * d + j]);
    let y: Vec<f64> = (0..n)
        .map(|i| (1.3 * x[(i, 0)]).sin() - 0.2 * x[(i, 2)])
        .collect();
    let cfg = SvgpConfig {
        num_inducing: 21,
        inducing_init: InducingInit::RandomSubset,
        seed: 3,
        ..SvgpConfig::default()
    };
    let run = || {
        let mut s = Svgp::new(&cfg, x.as_ref(), &y).unwrap();
        let (e, g) = s.elbo_and_grad(x.as_ref(), &y, n).unwrap();
        let g = g.clone();
        let mut out = vec![e];
        out.extend(s.flat_grad(&g).unwrap());
        let Prediction { mean: m, var: v } = s.predict_f(x.subrows(0, 9)).unwrap();
        out.extend(m);
        out.extend(v);
        out
    };
    let base = with_isa(Isa::Scalar, run);
    for l in levels() {
        let got = with_isa(l, run);
        if l < Isa::Avx2Fma {
            assert_eq!(bits(&got), bits(&base), "svgp at {l:?}");
        } else {
            for (a, b) in got.iter().zip(&base) {
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "svgp at {l:?}: {a} vs {b}"
                );
            }
        }
    }
}
