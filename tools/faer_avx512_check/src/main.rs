//! faer's level-3 rates at the SVGP step's shapes (M = 512, B = 128), against this core's f64
//! FMA peak (a register-only loop of independent AVX-512 / AVX2 FMAs; f32 too): the ceiling any GEMM
//! micro-kernel could reach here. `docs/design/svgp-speed.md` turns these into the floor of the step.
use faer::{Mat, Par};
use std::time::Instant;

/// `$name(n)`: f64 FLOP/s of `$chains` independent FMA chains of `$lanes`-lane vectors, `n`
/// rounds (2 flops per lane and FMA), with the target feature `$feat`.
macro_rules! fma_peak {
    ($name:ident, $feat:literal, $set1:ident, $fmadd:ident, $store:ident, $lanes:expr, $chains:expr) => {
        fma_peak!($name, f64, $feat, $set1, $fmadd, $store, $lanes, $chains);
    };
    ($name:ident, $t:ty, $feat:literal, $set1:ident, $fmadd:ident, $store:ident, $lanes:expr, $chains:expr) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $name(n: usize) -> f64 {
            use std::arch::x86_64::*;
            let a = $set1(1.000_000_1);
            let b = $set1(0.999_999_9);
            let mut acc = [$set1(0.0); $chains];
            let t = Instant::now();
            for _ in 0..n {
                for x in acc.iter_mut() {
                    *x = $fmadd(a, b, *x);
                }
            }
            let e = t.elapsed().as_secs_f64();
            let mut s = [0.0 as $t; $lanes];
            for x in acc {
                let mut t = [0.0 as $t; $lanes];
                $store(t.as_mut_ptr(), x);
                for k in 0..$lanes {
                    s[k] += t[k];
                }
            }
            std::hint::black_box(s);
            (n * $chains * $lanes * 2) as f64 / e
        }
    };
}
fma_peak!(fma_peak_avx512, "avx512f", _mm512_set1_pd, _mm512_fmadd_pd, _mm512_storeu_pd, 8, 16);
fma_peak!(fma_peak_avx2, "avx2,fma", _mm256_set1_pd, _mm256_fmadd_pd, _mm256_storeu_pd, 4, 12);
// f32: the ceiling of the SAC update's f32 GEMMs (crates/rl/benches/sac_speed.rs).
fma_peak!(fma_peak_avx512_f32, f32, "avx512f", _mm512_set1_ps, _mm512_fmadd_ps, _mm512_storeu_ps, 16, 16);
fma_peak!(fma_peak_avx2_f32, f32, "avx2,fma", _mm256_set1_ps, _mm256_fmadd_ps, _mm256_storeu_ps, 8, 12);

fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        let (mut p512, mut p256) = (0.0f64, 0.0f64);
        for _ in 0..3 {
            if is_x86_feature_detected!("avx512f") {
                p512 = p512.max(unsafe { fma_peak_avx512(20_000_000) });
            }
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                p256 = p256.max(unsafe { fma_peak_avx2(20_000_000) });
            }
        }
        println!("f64 FMA peak: AVX-512 {:.1} GFLOP/s, AVX2 {:.1} GFLOP/s", p512 / 1e9, p256 / 1e9);
        let (mut q512, mut q256) = (0.0f64, 0.0f64);
        for _ in 0..3 {
            if is_x86_feature_detected!("avx512f") {
                q512 = q512.max(unsafe { fma_peak_avx512_f32(20_000_000) });
            }
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                q256 = q256.max(unsafe { fma_peak_avx2_f32(20_000_000) });
            }
        }
        println!("f32 FMA peak: AVX-512 {:.1} GFLOP/s, AVX2 {:.1} GFLOP/s", q512 / 1e9, q256 / 1e9);
    }
    let n = 512;
    let a = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0);
    let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 2) % 13) as f64 / 13.0);
    let spd = &a * a.transpose() + Mat::<f64>::identity(n, n) * (n as f64);
    let k = Mat::<f64>::from_fn(n, 128, |i, j| ((i * 3 + j) % 7) as f64);
    let lm = spd.llt(faer::Side::Lower).unwrap().L().to_owned();
    let mut c = Mat::<f64>::zeros(n, n);
    let best = |f: &mut dyn FnMut()| {
        let mut b = f64::MAX;
        for _ in 0..30 {
            let t = Instant::now();
            f();
            b = b.min(t.elapsed().as_secs_f64());
        }
        b
    };
    #[allow(unused_mut)]
    let mut pars = vec![Par::Seq];
    #[cfg(feature = "par2")]
    pars.push(Par::rayon(2));
    for par in pars {
        let t = best(&mut || {
            faer::linalg::matmul::matmul(c.as_mut(), faer::Accum::Replace, a.as_ref(), b.as_ref(), 1.0, par)
        });
        println!("{par:?} gemm 512: {:.3} ms, {:.1} GFLOP/s", t * 1e3, 2.0 * (n as f64).powi(3) / t / 1e9);
        let t = best(&mut || {
            faer::linalg::matmul::matmul(c.as_mut(), faer::Accum::Replace, k.as_ref(), k.transpose(), 1.0, par)
        });
        println!("{par:?} gemm 512x128x512: {:.3} ms, {:.1} GFLOP/s", t * 1e3, 2.0 * (n * n * 128) as f64 / t / 1e9);
        let mut m = spd.clone();
        let mut buf = faer::dyn_stack::MemBuffer::new(
            faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
        );
        let t = best(&mut || {
            m.copy_from(&spd);
            faer::linalg::cholesky::llt::factor::cholesky_in_place(
                m.as_mut(),
                Default::default(),
                par,
                faer::dyn_stack::MemStack::new(&mut buf),
                Default::default(),
            )
            .unwrap();
        });
        println!("{par:?} chol 512 (+ copy): {:.3} ms, {:.1} GFLOP/s", t * 1e3, (n as f64).powi(3) / 3.0 / t / 1e9);
        let mut x = k.clone();
        let t = best(&mut || {
            x.copy_from(&k);
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(lm.as_ref(), x.as_mut(), par);
        });
        println!("{par:?} trsm 512x128 (+ copy): {:.3} ms, {:.1} GFLOP/s", t * 1e3, (n * n * 128) as f64 / t / 1e9);
    }
}
