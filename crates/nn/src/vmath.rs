//! Vectorisable `f32` elementary functions for the activations of `f32` networks: `expm1` and
//! `tanh` written as branch-free polynomials (Cody & Waite's range reduction, a degree-7 Taylor
//! polynomial of `expm1` on `|r| ≤ ln 2 / 2`, the scale `2ⁿ` built from its bits), so that a
//! slice of them compiles to SIMD code, with AVX2 chosen at run time where the CPU has it.
//!
//! glibc's `tanhf` / `expf` are scalar library calls: in a CSIL update (LayerNorm + tanh critics,
//! ELU policies, 64-wide) they were 35 % of the time. These are accurate to a few ulp (tested
//! against `f64` on a dense grid: `expm1` ≤ 3 ε, `tanh` ≤ 4 ε relative, ε = `f32::EPSILON`), not correctly rounded; the `f64` networks keep libm's functions.
//!
//! A leaf module: the vector-state hygiene (`clear_simd_upper`) lives here and `float` uses it.

/// `1.5 · 2²³`: `(y + ROUND) − ROUND` is `y` rounded to the nearest integer for `|y| < 2²²`.
const ROUND: f32 = 12_582_912.0;
const LOG2E: f32 = std::f32::consts::LOG2_E;
/// `ln 2` split (Cephes' `expf`): `n · LN2_HI` is exact for the `|n| ≤ 128` used here.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;

/// `eˣ − 1`, accurate near 0; `−1` below `−88`, `+∞` above `88.72`, NaN for NaN.
#[inline(always)]
pub fn expm1_f32(x: f32) -> f32 {
    let xc = x.clamp(-88.0, 89.0);
    let n = (xc * LOG2E + ROUND) - ROUND;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    // expm1(r), |r| ≤ 0.3466: the Taylor series to r⁷ (truncation < 1.3e-8 relative)
    let p = r + r
        * r
        * (0.5
            + r * (1.0 / 6.0
                + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r / 5040.0)))));
    // 2ⁿ for n ∈ [−127, 127] (n = −127 gives 0, so the result is −1); n = 128 (x > 88.38) as
    // 2¹²⁷ · 2 (eˣ − 1 is eˣ there)
    let m = n.min(127.0);
    // the integer m + 127 ∈ [0, 254] sits in the low mantissa bits of ROUND + m + 127 (ulp 1);
    // shifted into the exponent field it is 2ᵐ (no float-to-int conversion, which AVX2 lacks
    // in a saturating form)
    let s = f32::from_bits((ROUND + (m + 127.0)).to_bits() << 23);
    let y = if n > m {
        s * (2.0 * p + 2.0)
    } else {
        s * p + (s - 1.0)
    };
    // NaN in, NaN out (the clamp and the cast above would not keep it)
    if x.is_nan() {
        x
    } else {
        y
    }
}

/// `tanh(x) = expm1(2x) / (expm1(2x) + 2)`, the argument clamped to `±9` (where `tanh` is `±1`
/// in `f32`).
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    let e = expm1_f32(2.0 * x.clamp(-9.0, 9.0));
    let t = e / (e + 2.0);
    if x.is_nan() {
        x
    } else {
        t
    }
}

/// `x ← tanh(x)` elementwise.
pub fn tanh_slice_f32(x: &mut [f32]) {
    #[inline(always)]
    fn body(x: &mut [f32]) {
        x.iter_mut().for_each(|v| *v = tanh_f32(*v));
    }
    wide!(body(x) with (x: &mut [f32]));
}

/// `x ← α expm1(x)` where `x ≤ 0` (ELU), elementwise.
pub fn elu_slice_f32(x: &mut [f32], alpha: f32) {
    #[inline(always)]
    fn body(x: &mut [f32], alpha: f32) {
        x.iter_mut().for_each(|v| {
            let e = alpha * expm1_f32(*v);
            *v = if *v <= 0.0 { e } else { *v };
        });
    }
    wide!(body(x, alpha) with (x: &mut [f32], alpha: f32));
}

/// `body(args)` compiled for AVX2 when the CPU has it (detected at run time), else for the
/// baseline target; the same IEEE operations (no FMA contraction) and so the same bits either way.
macro_rules! wide {
    ($body:ident($($arg:expr),*) with ($($p:ident : $pt:ty),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($p: $pt),*) {
                $body($($p),*)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (detected).
                unsafe { avx2($($arg),*) };
                clear_simd_upper();
            } else {
                $body($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $body($($arg),*)
        }
    }};
}
use wide;

/// Clears the upper halves of the SIMD registers (`vzeroupper`) when the CPU has AVX, after
/// every faer product and every AVX2 kernel.
///
/// faer's AVX-512 kernels return with dirty upper register state; every later non-VEX SSE
/// instruction (all scalar code built for the baseline x86-64 target: activations, the policy
/// heads, Adam) then pays a transition penalty (`gprl_gp::linalg` measured an `exp` loop 25×
/// slower). A no-op on other CPUs and architectures.
#[inline]
pub(crate) fn clear_simd_upper() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (detected), which is all vzeroupper needs.
            unsafe { vzeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn vzeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> impl Iterator<Item = f32> {
        // dense near 0, coarse to ±100, the special points
        (-200_000..=200_000)
            .map(|i| i as f32 * 5e-4)
            .chain((-10_000..=10_000).map(|i| i as f32 * 1e-2))
            .chain((-2000..=2000).map(|i| i as f32 * 1e-7))
            .chain([0.0, -0.0, 1e-30, -1e-30, 88.0, 88.7, -88.0, -1e4, 1e4])
    }

    #[test]
    fn expm1_is_within_3_eps_of_f64() {
        let mut worst = 0.0f64;
        for x in grid() {
            let want = (x as f64).exp_m1();
            let got = expm1_f32(x) as f64;
            if want.abs() > f32::MAX as f64 {
                assert!(got.is_infinite() || got > 3e38, "{x}: {got}");
                continue;
            }
            let rel = (got - want).abs() / want.abs().max(1e-38);
            worst = worst.max(rel);
            assert!(
                rel <= 3.0 * f32::EPSILON as f64,
                "expm1({x}) = {got}, want {want}"
            );
        }
        assert!(worst > 0.0);
        assert_eq!(expm1_f32(-200.0), -1.0);
        assert!(expm1_f32(f32::NAN).is_nan());
        assert_eq!(expm1_f32(0.0), 0.0);
    }

    #[test]
    fn tanh_is_within_4_eps_of_f64() {
        for x in grid() {
            let want = (x as f64).tanh();
            let got = tanh_f32(x) as f64;
            let rel = (got - want).abs() / want.abs().max(1e-38);
            assert!(
                rel <= 4.0 * f32::EPSILON as f64,
                "tanh({x}) = {got}, want {want}"
            );
            assert!(got.abs() <= 1.0);
        }
        assert_eq!(tanh_f32(50.0), 1.0);
        assert_eq!(tanh_f32(-50.0), -1.0);
        assert!(tanh_f32(f32::NAN).is_nan());
        assert_eq!(tanh_f32(0.0), 0.0);
    }

    #[test]
    fn slices_equal_the_scalar_functions() {
        // the slices run the AVX2 build where the CPU has it, the scalar calls the baseline one
        let xs: Vec<f32> = grid().step_by(7).collect();
        let mut t = xs.clone();
        tanh_slice_f32(&mut t);
        let mut e = xs.clone();
        elu_slice_f32(&mut e, 1.3);
        for (i, x) in xs.iter().enumerate() {
            assert_eq!(t[i].to_bits(), tanh_f32(*x).to_bits(), "{x}");
            let want = if *x <= 0.0 { 1.3 * expm1_f32(*x) } else { *x };
            assert_eq!(e[i].to_bits(), want.to_bits(), "{x}");
        }
    }
}
