//! Vectorised elementwise kernels for the SVGP hot loops: `exp` (for the squared-exponential
//! kernel matrices), the Adam update and the dot products of the fused kernel reverse, compiled
//! for AVX2 (and FMA) as well as for the baseline target and picked at run time, so the crate
//! itself stays a baseline x86-64 build.
//!
//! The code is plain scalar Rust that LLVM vectorises (the reductions use AVX intrinsics with
//! the baseline's lane order). The variant is chosen by [`super::dispatch`] (one detection, a
//! switch to force a lower level). Only `exp` differs between variants (fused multiply-adds at
//! [`Isa::Avx2Fma`]; every variant stays within 2 ulp of the platform's `f64::exp`); everything
//! else returns the same bits at every level.
//!
//! `exp` follows the classic argument reduction of fdlibm's `e_exp.c` (Sun Microsystems, 1993):
//! `x = n ln 2 + r`, `|r| ≤ ½ ln 2`, with `ln 2` split in a high part whose product with `n` is
//! exact and a low part, then `eʳ` from its degree-13 Taylor polynomial (truncation error below
//! `4·10⁻¹⁸` on the interval), scaled by `2ⁿ` in two steps so subnormal results come out right.
//! Measured against the platform's `f64::exp`: at most 2 ulp apart (see the tests).

use super::dispatch::{isa, multiversion, multiversion_fma, note_ran, Isa};

multiversion_fma! {
    /// `v[i] ← scale · exp(v[i])` (the tests' handle on the dispatched `exp`).
    #[cfg(test)]
    pub fn exp_scaled_in_place(v: &mut [f64], scale: f64) {
        for x in v.iter_mut() {
            *x = scale * exp_one::<FMA>(*x);
        }
    }
}

const LOG2E: f64 = std::f64::consts::LOG2_E;
/// `1.5 · 2⁵²`: adding it rounds to an integer held in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;
/// fdlibm's `ln2HI` = 6.93147180369123816490e-1 (32 significant bits, so `n · LN2_HI` is exact).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
/// fdlibm's `ln2LO` = 1.90821492927058770002e-10.
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// `1/k!`, k = 2..=13.
const INV_FACT: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `a · b + c`, fused (one rounding) when `FMA`: only instantiate `FMA = true` inside code
/// compiled with the `fma` target feature.
#[inline(always)]
fn mla<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

#[inline(always)]
fn exp_one<const FMA: bool>(x: f64) -> f64 {
    // clamp so that n stays in [-1077, 1025]; exp(-746) rounds to 0, exp(710) to +inf
    let xc = x.clamp(-746.0, 710.0);
    let t = xc * LOG2E + SHIFTER;
    let nf = t - SHIFTER;
    let n = (t.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    let r = (xc - nf * LN2_HI) - nf * LN2_LO;
    // eʳ − 1 = r + r² (1/2 + r/6 + …)
    let mut p = INV_FACT[11];
    for &c in INV_FACT[..11].iter().rev() {
        p = mla::<FMA>(p, r, c);
    }
    let er = 1.0 + mla::<FMA>(r * r, p, r);
    // 2ⁿ = 2^n1 · 2^n2 with both halves normal
    let t1 = nf * 0.5 + SHIFTER;
    let n1 = (t1.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    let n2 = n - n1;
    let s1 = f64::from_bits(((n1 + 1023) as u64) << 52);
    let s2 = f64::from_bits(((n2 + 1023) as u64) << 52);
    let y = er * s1 * s2;
    if x.is_nan() {
        x
    } else {
        y
    }
}

multiversion! {
    /// One Adam step on a block, PyTorch's rule (`torch.optim.Adam`, no weight decay) for the
    /// gradient `sign · g` of the minimised objective: `m ← β₁m + (1−β₁)ĝ`, `v ← β₂v + (1−β₂)ĝ²`,
    /// `p ← p − step · m / (√(v · inv_c2) + ε)` with `step = lr / (1 − β₁ᵗ)`, `inv_c2 = 1/(1 − β₂ᵗ)`.
    pub fn adam_block(
        p: &mut [f64],
        g: &[f64],
        m: &mut [f64],
        v: &mut [f64],
        sign: f64,
        beta1: f64,
        beta2: f64,
        step: f64,
        inv_c2: f64,
        eps: f64,
    ) {
        let n = p.len();
        assert!(g.len() == n && m.len() == n && v.len() == n, "adam_block lengths");
        let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
        for i in 0..n {
            let gi = sign * g[i];
            let mi = beta1 * m[i] + (1.0 - beta1) * gi;
            let vi = beta2 * v[i] + (1.0 - beta2) * gi * gi;
            m[i] = mi;
            v[i] = vi;
            p[i] -= step * mi / ((vi * inv_c2).sqrt() + eps);
        }
    }
}

multiversion! {
    /// [`adam_block`] (ascending, `sign = −1`) on a column `p` of a variational square root
    /// whose first entry is the diagonal, with the gradient `g_i + kl_scale · p_i` (and
    /// `− kl_scale / p_0` on the diagonal) formed on the fly.
    pub fn adam_block_kl(
        p: &mut [f64],
        g: &[f64],
        m: &mut [f64],
        v: &mut [f64],
        kl_scale: f64,
        beta1: f64,
        beta2: f64,
        step: f64,
        inv_c2: f64,
        eps: f64,
    ) {
        let n = p.len();
        assert!(g.len() == n && m.len() == n && v.len() == n, "adam_block_kl lengths");
        if n == 0 {
            return;
        }
        let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
        let upd = |p: &mut f64, gt: f64, m: &mut f64, v: &mut f64| {
            let gi = -gt;
            let mi = beta1 * *m + (1.0 - beta1) * gi;
            let vi = beta2 * *v + (1.0 - beta2) * gi * gi;
            *m = mi;
            *v = vi;
            *p -= step * mi / ((vi * inv_c2).sqrt() + eps);
        };
        let g0 = (g[0] + kl_scale * p[0]) - kl_scale / p[0];
        upd(&mut p[0], g0, &mut m[0], &mut v[0]);
        for i in 1..n {
            let gt = g[i] + kl_scale * p[i];
            upd(&mut p[i], gt, &mut m[i], &mut v[i]);
        }
    }
}

/// `Σ aᵢ bᵢ` in eight interleaved partial sums (lane `l` sums the indices `≡ l mod 8`, then
/// the lanes are added pairwise), with AVX intrinsics at [`Isa::Avx`] and up; the baseline version does the
/// same additions in the same order, so both give the same bits.
#[inline]
pub fn dot8(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let level = isa();
    note_ran(level.min(Isa::Avx));
    #[cfg(target_arch = "x86_64")]
    {
        if level >= Isa::Avx {
            // SAFETY: `isa()` never exceeds what the CPU supports.
            return unsafe { dot8_avx(a, b) };
        }
    }
    let mut acc = [0.0f64; 8];
    let full = n / 8 * 8;
    for (ca, cb) in a[..full].chunks_exact(8).zip(b[..full].chunks_exact(8)) {
        for l in 0..8 {
            acc[l] += ca[l] * cb[l];
        }
    }
    let mut s = reduce8(&acc);
    for i in full..n {
        s += a[i] * b[i];
    }
    s
}

/// Lanes 0–3 and 4–7 of the eight partial sums, as two 256-bit registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn lanes8(lo: std::arch::x86_64::__m256d, hi: std::arch::x86_64::__m256d) -> [f64; 8] {
    use std::arch::x86_64::_mm256_storeu_pd;
    let mut out = [0.0f64; 8];
    // SAFETY: out holds 8 f64, written 4 at a time.
    unsafe {
        _mm256_storeu_pd(out.as_mut_ptr(), lo);
        _mm256_storeu_pd(out.as_mut_ptr().add(4), hi);
    }
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn dot8_avx(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd};
    let n = a.len().min(b.len());
    let full = n / 8 * 8;
    let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    let mut i = 0;
    while i < full {
        // SAFETY: i + 8 <= full <= len of both slices.
        unsafe {
            let (pa, pb) = (a.as_ptr().add(i), b.as_ptr().add(i));
            lo = _mm256_add_pd(lo, _mm256_mul_pd(_mm256_loadu_pd(pa), _mm256_loadu_pd(pb)));
            hi = _mm256_add_pd(
                hi,
                _mm256_mul_pd(_mm256_loadu_pd(pa.add(4)), _mm256_loadu_pd(pb.add(4))),
            );
        }
        i += 8;
    }
    // SAFETY: AVX is enabled in this function.
    let mut s = reduce8(&unsafe { lanes8(lo, hi) });
    for i in full..n {
        s += a[i] * b[i];
    }
    s
}

/// `out[q] = dot8(v, cols[q][offset..offset + v.len()])` for up to four columns, in one pass
/// over `v` (the same bits as separate [`dot8`] calls).
#[inline]
pub fn dot8_many(v: &[f64], cols: &[&[f64]], offset: usize, out: &mut [f64]) {
    assert!(
        cols.len() <= 4 && out.len() == cols.len(),
        "dot8_many takes up to 4 columns"
    );
    let n = v.len();
    for c in cols {
        assert!(c.len() >= offset + n, "dot8_many column too short");
    }
    #[cfg(target_arch = "x86_64")]
    {
        if cols.len() == 4 && isa() >= Isa::Avx {
            note_ran(Isa::Avx);
            // SAFETY: `isa()` never exceeds what the CPU supports; lengths checked above.
            unsafe { dot8x4_avx(v, cols, offset, out) };
            return;
        }
    }
    for (q, c) in cols.iter().enumerate() {
        out[q] = dot8(v, &c[offset..offset + n]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn dot8x4_avx(v: &[f64], cols: &[&[f64]], offset: usize, out: &mut [f64]) {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd};
    let n = v.len();
    let full = n / 8 * 8;
    let p: [*const f64; 4] = [
        cols[0][offset..].as_ptr(),
        cols[1][offset..].as_ptr(),
        cols[2][offset..].as_ptr(),
        cols[3][offset..].as_ptr(),
    ];
    let mut lo = [_mm256_setzero_pd(); 4];
    let mut hi = [_mm256_setzero_pd(); 4];
    let mut i = 0;
    while i < full {
        // SAFETY: i + 8 <= full <= n and every column holds offset + n entries.
        unsafe {
            let x0 = _mm256_loadu_pd(v.as_ptr().add(i));
            let x1 = _mm256_loadu_pd(v.as_ptr().add(i + 4));
            for q in 0..4 {
                let y0 = _mm256_loadu_pd(p[q].add(i));
                let y1 = _mm256_loadu_pd(p[q].add(i + 4));
                lo[q] = _mm256_add_pd(lo[q], _mm256_mul_pd(x0, y0));
                hi[q] = _mm256_add_pd(hi[q], _mm256_mul_pd(x1, y1));
            }
        }
        i += 8;
    }
    for q in 0..4 {
        // SAFETY: AVX is enabled in this function.
        let mut s = reduce8(&unsafe { lanes8(lo[q], hi[q]) });
        let c = &cols[q][offset..offset + n];
        for k in full..n {
            s += v[k] * c[k];
        }
        out[q] = s;
    }
}

/// `Σ aᵢ²`, as [`dot8`]`(a, a)`.
#[inline]
pub fn sumsq8(a: &[f64]) -> f64 {
    dot8(a, a)
}

/// `Σ aᵢ` in eight interleaved partial sums, like [`dot8`].
#[inline]
pub fn sum8(a: &[f64]) -> f64 {
    let level = isa();
    note_ran(level.min(Isa::Avx));
    #[cfg(target_arch = "x86_64")]
    {
        if level >= Isa::Avx {
            // SAFETY: `isa()` never exceeds what the CPU supports.
            return unsafe { sum8_avx(a) };
        }
    }
    let mut acc = [0.0f64; 8];
    let full = a.len() / 8 * 8;
    for c in a[..full].chunks_exact(8) {
        for l in 0..8 {
            acc[l] += c[l];
        }
    }
    let mut s = reduce8(&acc);
    for x in &a[full..] {
        s += x;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn sum8_avx(a: &[f64]) -> f64 {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_setzero_pd};
    let full = a.len() / 8 * 8;
    let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    let mut i = 0;
    while i < full {
        // SAFETY: i + 8 <= full <= a.len().
        unsafe {
            lo = _mm256_add_pd(lo, _mm256_loadu_pd(a.as_ptr().add(i)));
            hi = _mm256_add_pd(hi, _mm256_loadu_pd(a.as_ptr().add(i + 4)));
        }
        i += 8;
    }
    // SAFETY: AVX is enabled in this function.
    let mut s = reduce8(&unsafe { lanes8(lo, hi) });
    for x in &a[full..] {
        s += x;
    }
    s
}

#[inline(always)]
fn reduce8(acc: &[f64; 8]) -> f64 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

multiversion_fma! {
    /// `out[i] ← scale · exp(min(dot[i] − ½(sq[i] + sq_j), 0))`: one column of a
    /// squared-exponential kernel matrix from the inner products `dot` (in `out` on entry) and
    /// the squared norms (`−½ r² = a·b − ½|a|² − ½|b|²`).
    pub fn se_column_from_dots(out: &mut [f64], sq: &[f64], sq_j: f64, scale: f64) {
        let n = out.len();
        let sq = &sq[..n];
        for i in 0..n {
            let e = (out[i] - 0.5 * (sq[i] + sq_j)).min(0.0);
            out[i] = scale * exp_one::<FMA>(e);
        }
    }
}

multiversion_fma! {
    /// `v[i] ← scale · exp(−½ v[i])`: squared-exponential kernel values from squared scaled
    /// distances (within 2 ulp of `f64::exp`).
    pub fn se_from_sq_dists(v: &mut [f64], scale: f64) {
        for x in v.iter_mut() {
            *x = scale * exp_one::<FMA>(-0.5 * *x);
        }
    }
}

multiversion! {
    /// `y ← y + a · x` (elementwise, the same bits at every level).
    pub fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += a * *xi;
        }
    }
}

multiversion! {
    /// `acc ← acc + (x − c)²` (elementwise; one input dimension of squared distances from the
    /// point `c` to points stored by dimension; the same bits at every level).
    pub fn add_sq_diff(acc: &mut [f64], x: &[f64], c: f64) {
        for (a, xi) in acc.iter_mut().zip(x) {
            let t = *xi - c;
            *a += t * t;
        }
    }
}

/// fdlibm's `π/2` in three parts (`e_rem_pio2.c`: `pio2_1`, `pio2_2`, `pio2_3`, 33 bits each),
/// so that `n · PIO2_1` and `n · PIO2_2` are exact for `|n| < 2²⁰`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
/// Above this `|x|` the three-part reduction is not exact enough: libm's `cos` is used.
const COS_REDUCE_MAX: f64 = 1.0e5;
/// fdlibm's `__kernel_sin` coefficients (`k_sin.c`), `sin r ≈ r + r³ (S1 + r² (S2 + …))` on
/// `|r| ≤ π/4`.
const SIN_C: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_007e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
/// fdlibm's `__kernel_cos` coefficients (`k_cos.c`).
const COS_C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// An argument [`cos_one`] does not take: beyond [`COS_REDUCE_MAX`], infinite or NaN.
#[inline(always)]
fn is_far(x: f64) -> bool {
    x.abs() > COS_REDUCE_MAX || x.is_nan()
}

/// `cos x` for `|x| ≤ 10⁵`, branch-free: `x = n π/2 + r` (three-part Cody-Waite), then fdlibm's
/// `sin` / `cos` kernels on `r` and the quadrant `n mod 4` as a select.
#[inline(always)]
fn cos_one<const FMA: bool>(x: f64) -> f64 {
    let t = x * std::f64::consts::FRAC_2_PI + SHIFTER;
    let nf = t - SHIFTER;
    // the low mantissa bits of t hold n (SHIFTER ≡ 0 mod 4)
    let q = t.to_bits() & 3;
    let r = ((x - nf * PIO2_1) - nf * PIO2_2) - nf * PIO2_3;
    let z = r * r;
    let mut ps = SIN_C[5];
    for &c in SIN_C[..5].iter().rev() {
        ps = mla::<FMA>(ps, z, c);
    }
    let sin_r = mla::<FMA>(r * z, ps, r);
    let mut pc = COS_C[5];
    for &c in COS_C[..5].iter().rev() {
        pc = mla::<FMA>(pc, z, c);
    }
    // k_cos.c: w = 1 − z/2, cos r = w + (((1 − w) − z/2) + z² pc)
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos_r = w + (((1.0 - w) - hz) + z * z * pc);
    let v = if q & 1 == 0 { cos_r } else { sin_r };
    // negative in quadrants 1 and 2: flip the sign bit by ((q + 1) & 2) << 62
    f64::from_bits(v.to_bits() ^ (((q + 1) & 2) << 62))
}

multiversion_fma! {
    /// `v[i] ← cos v[i]` (random Fourier features): within 2 ulp (and 2e-16 absolute) of
    /// `f64::cos`; `|x| > 10⁵`, infinities and NaN go through `f64::cos`.
    pub fn cos_in_place(v: &mut [f64]) {
        // the rare far arguments first (their slots then hold the answer, kept below), so that
        // the main loop is a plain map
        let far = v.iter().any(|x| is_far(*x));
        let keep: Vec<(usize, f64)> = if far {
            v.iter()
                .enumerate()
                .filter(|(_, x)| is_far(**x))
                .map(|(i, x)| (i, x.cos()))
                .collect()
        } else {
            Vec::new()
        };
        for x in v.iter_mut() {
            *x = cos_one::<FMA>(*x);
        }
        for (i, c) in keep {
            v[i] = c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::dispatch::{last_ran, with_isa};

    use crate::linalg::dispatch::supported_isas as levels;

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

    const LENS: [usize; 9] = [0, 1, 3, 4, 7, 8, 9, 17, 259];

    #[test]
    fn exp_kernels_at_every_level() {
        let xs = noise(4001, 1, -745.0, 709.0);
        let small = noise(4001, 2, -3.0, 0.0);
        let scalar = |f: &dyn Fn() -> Vec<f64>| with_isa(Isa::Scalar, f);
        for l in levels() {
            for src in [&xs, &small] {
                let run = || {
                    let mut v = src.clone();
                    exp_scaled_in_place(&mut v, 0.75);
                    v
                };
                let base = scalar(&run);
                let got = with_isa(l, || {
                    let v = run();
                    assert_eq!(last_ran(), Some(l), "exp_scaled_in_place at {l:?}");
                    v
                });
                if l < Isa::Avx2Fma {
                    assert_eq!(bits(&got), bits(&base), "exp at {l:?}");
                }
                for ((x, y), b) in src.iter().zip(&got).zip(&base) {
                    let e = 0.75 * x.exp();
                    if e >= f64::MIN_POSITIVE {
                        assert!(ulps(*y, e) <= 2, "exp({x}) at {l:?}: {y} vs {e}");
                        assert!(ulps(*b, e) <= 2, "scalar exp({x})");
                    }
                }
            }
            // se_column_from_dots
            for n in LENS {
                let dots = noise(n, 3 + n as u64, -2.0, 2.0);
                let sq = noise(n, 4 + n as u64, 0.0, 6.0);
                let run = || {
                    let mut out = dots.clone();
                    se_column_from_dots(&mut out, &sq, 1.25, 0.5);
                    out
                };
                let base = scalar(&run);
                let got = with_isa(l, run);
                if l < Isa::Avx2Fma {
                    assert_eq!(bits(&got), bits(&base), "se_column n = {n} at {l:?}");
                }
                for (i, (y, b)) in got.iter().zip(&base).enumerate() {
                    let e = 0.5 * (dots[i] - 0.5 * (sq[i] + 1.25)).min(0.0).exp();
                    assert!(
                        ulps(*y, e) <= 2 && ulps(*b, e) <= 2,
                        "se_column {i} at {l:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn adam_kernels_same_bits_at_every_level() {
        for l in levels() {
            for n in LENS {
                let p0 = noise(n, 10 + n as u64, 0.2, 2.0);
                let g = noise(n, 11 + n as u64, -3.0, 3.0);
                let m0 = noise(n, 12 + n as u64, -0.5, 0.5);
                let v0 = noise(n, 13 + n as u64, 0.0, 0.7);
                let run = |kl: bool| {
                    let (mut p, mut m, mut v) = (p0.clone(), m0.clone(), v0.clone());
                    for t in 1..=3 {
                        let (step, inv_c2) = (
                            0.01 / (1.0 - 0.9f64.powi(t)),
                            1.0 / (1.0 - 0.999f64.powi(t)),
                        );
                        if kl {
                            adam_block_kl(
                                &mut p, &g, &mut m, &mut v, 0.3, 0.9, 0.999, step, inv_c2, 1e-8,
                            );
                        } else {
                            adam_block(
                                &mut p, &g, &mut m, &mut v, -1.0, 0.9, 0.999, step, inv_c2, 1e-8,
                            );
                        }
                    }
                    [bits(&p), bits(&m), bits(&v)]
                };
                for kl in [false, true] {
                    let base = with_isa(Isa::Scalar, || run(kl));
                    let got = with_isa(l, || {
                        let r = run(kl);
                        assert_eq!(last_ran(), Some(l));
                        r
                    });
                    assert_eq!(got, base, "adam (kl = {kl}) n = {n} at {l:?}");
                }
            }
        }
    }

    #[test]
    fn reductions_same_bits_at_every_level() {
        for l in levels() {
            for n in LENS {
                let a = noise(n + 5, 20 + n as u64, -2.0, 2.0);
                let b = noise(n + 5, 21 + n as u64, -1.0, 3.0);
                let c = noise(n + 5, 22 + n as u64, -4.0, 1.0);
                let run = || {
                    let (x, y) = (&a[..n], &b[..n]);
                    let mut r = vec![dot8(x, y), sumsq8(x), sum8(x), dot8(&b, &c)];
                    let cols: [&[f64]; 4] = [&b, &c, &a, &b];
                    for k in 1..=4 {
                        for offset in [0, 3, 5] {
                            let mut out = vec![0.0; k];
                            dot8_many(x, &cols[..k], offset, &mut out);
                            r.extend(out);
                        }
                    }
                    bits(&r)
                };
                let base = with_isa(Isa::Scalar, || {
                    let r = run();
                    assert_eq!(last_ran(), Some(Isa::Scalar));
                    r
                });
                let got = with_isa(l, || {
                    let r = run();
                    assert_eq!(last_ran(), Some(l.min(Isa::Avx)));
                    r
                });
                assert_eq!(got, base, "reductions n = {n} at {l:?}");
            }
        }
    }

    #[test]
    fn clear_simd_upper_at_every_level_keeps_values() {
        for l in levels() {
            let v = with_isa(l, || {
                let a = noise(33, 30, -1.0, 1.0);
                let d = dot8(&a, &a);
                crate::linalg::dispatch::clear_simd_upper();
                (d, dot8(&a, &a))
            });
            assert_eq!(v.0.to_bits(), v.1.to_bits());
        }
    }

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn cos_matches_std_at_every_level() {
        let mut xs = noise(20_000, 11, -30.0, 30.0);
        xs.extend(noise(5_000, 12, -1e5, 1e5));
        xs.extend(noise(2_000, 13, -1e-6, 1e-6));
        // near the zeros and the quadrant edges
        for k in -200..200 {
            let c = k as f64 * std::f64::consts::FRAC_PI_2;
            xs.extend([c, c + 1e-9, c - 1e-9, c + std::f64::consts::FRAC_PI_4]);
        }
        xs.extend([0.0, -0.0, 2e5, -3e7, f64::INFINITY, f64::NAN, 1e300]);
        let mut first: Option<Vec<u64>> = None;
        for l in levels() {
            let mut v = xs.clone();
            with_isa(l, || cos_in_place(&mut v));
            assert_eq!(last_ran(), Some(l));
            for (x, c) in xs.iter().zip(&v) {
                let want = x.cos();
                if want.is_nan() {
                    assert!(c.is_nan(), "cos({x}) = {c}");
                    continue;
                }
                let ulp = (want.abs().max(f64::MIN_POSITIVE)).to_bits();
                let ulp = f64::from_bits(ulp + 1) - f64::from_bits(ulp);
                let err = (c - want).abs();
                assert!(
                    err <= (2.0 * ulp).max(2.0e-16),
                    "{l:?}: cos({x}) = {c}, want {want} ({} ulp)",
                    err / ulp
                );
            }
            if l != Isa::Avx2Fma {
                // every level without FMA gives the same bits
                let b = bits(&v);
                match &first {
                    None => first = Some(b),
                    Some(f) => assert_eq!(f, &b, "{l:?}"),
                }
            }
        }
    }

    #[test]
    fn se_from_sq_dists_is_the_kernel() {
        let d2 = noise(301, 5, 0.0, 40.0);
        for l in levels() {
            let mut v = d2.clone();
            with_isa(l, || se_from_sq_dists(&mut v, 1.7));
            for (r2, k) in d2.iter().zip(&v) {
                let want = 1.7 * (-0.5 * r2).exp();
                assert!((k - want).abs() <= 4.0 * f64::EPSILON * want, "{l:?} {r2}");
            }
        }
    }

    #[test]
    fn exp_matches_std_within_two_ulp() {
        let mut xs: Vec<f64> = (0..200_001)
            .map(|i| -750.0 + 760.0 * i as f64 / 200_000.0)
            .collect();
        xs.extend((0..20_001).map(|i| -1.0 + 2.0 * i as f64 / 20_000.0));
        xs.extend([
            0.0, -0.0, 1e-300, -1e-300, -745.1, -708.5, 709.7, 709.8, -1e9, 1e9,
        ]);
        let mut v = xs.clone();
        exp_scaled_in_place(&mut v, 1.0);
        let mut worst = 0;
        for (x, y) in xs.iter().zip(&v) {
            let e = x.exp();
            if e == 0.0 || e.is_infinite() {
                assert_eq!(*y, e, "exp({x})");
            } else if e < f64::MIN_POSITIVE {
                // subnormal: absolute error of a couple of units of the smallest subnormal
                assert!((y - e).abs() <= 4.0 * 4.9e-324, "exp({x}) = {y} vs {e}");
            } else {
                worst = worst.max(ulps(*y, e));
            }
        }
        assert!(worst <= 2, "worst error {worst} ulp");
        let mut nan = [f64::NAN, 0.0];
        exp_scaled_in_place(&mut nan, 2.0);
        assert!(nan[0].is_nan());
        assert_eq!(nan[1], 2.0);
    }

    #[test]
    fn both_exp_variants_are_within_two_ulp_of_std() {
        let xs: Vec<f64> = (0..40_007).map(|i| -700.0 + 0.0176 * i as f64).collect();
        let mut b = xs.clone();
        exp_scaled_in_place(&mut b, 1.0);
        for (x, y) in xs.iter().zip(&b) {
            let e = x.exp();
            assert!(ulps(exp_one::<false>(*x), e) <= 2, "no-FMA exp({x})");
            assert!(ulps(*y, e) <= 2, "dispatched exp({x})");
        }
        let mut c = vec![0.0; 5];
        se_column_from_dots(&mut c, &[1.0, 2.0, 0.0, 4.0, 3.0], 2.0, 0.5);
        for (ci, sq) in c.iter().zip([1.0, 2.0, 0.0, 4.0, 3.0]) {
            let e: f64 = 0.5 * (-0.5f64 * (sq + 2.0)).exp();
            assert!(ulps(*ci, e) <= 2, "{ci} vs {e}");
        }
    }

    #[test]
    fn dot_and_sum_match_their_baseline_order() {
        let a: Vec<f64> = (0..1003)
            .map(|i| ((i * 7) % 13) as f64 * 0.37 - 2.0)
            .collect();
        let b: Vec<f64> = (0..1003)
            .map(|i| ((i * 5) % 11) as f64 * 0.21 - 1.0)
            .collect();
        for n in [0usize, 3, 8, 17, 1003] {
            let mut acc = [0.0f64; 8];
            let mut sacc = [0.0f64; 8];
            let full = n / 8 * 8;
            for i in 0..full {
                acc[i % 8] += a[i] * b[i];
                sacc[i % 8] += a[i];
            }
            let (mut d, mut s) = (reduce8(&acc), reduce8(&sacc));
            for i in full..n {
                d += a[i] * b[i];
                s += a[i];
            }
            assert_eq!(dot8(&a[..n], &b[..n]), d);
            let cols: Vec<&[f64]> = vec![&b[..], &a[..], &b[..], &a[..]];
            let mut out = [0.0; 4];
            dot8_many(&a[..n], &cols, 0, &mut out);
            assert_eq!(out[0], d);
            assert_eq!(out[2], d);
            assert_eq!(out[1], dot8(&a[..n], &a[..n]));
            assert_eq!(sum8(&a[..n]), s);
            let plain: f64 = a[..n].iter().zip(&b[..n]).map(|(x, y)| x * y).sum();
            assert!((d - plain).abs() <= 1e-12 * (1.0 + plain.abs()));
        }
    }

    #[test]
    fn adam_block_is_torch_adam() {
        // torch.optim.Adam([x], lr=0.1) on f = (x - 3)^2 from x = 0: after one step x = 0.1
        let (mut p, mut m, mut v) = ([0.0; 9], [0.0; 9], [0.0; 9]);
        let g = [-6.0; 9];
        adam_block(
            &mut p,
            &g,
            &mut m,
            &mut v,
            1.0,
            0.9,
            0.999,
            0.1 / (1.0 - 0.9),
            1.0 / (1.0 - 0.999),
            1e-8,
        );
        for x in p {
            assert!((x - 0.1).abs() < 1e-9);
        }
    }
}
