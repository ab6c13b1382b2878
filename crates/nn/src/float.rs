//! The scalar trait: the network runs in `f32` (PyTorch's default dtype, what DQN uses) or
//! `f64` (finite-difference checks, GP-adjacent models).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use std::fmt::{Debug, Display};
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// A real floating-point scalar faer's matmul accepts: implemented for `f32` and `f64` only
/// (sealed). Every method is the primitive's own (`f32::sqrt`, `f32::max`, ...), so generic code
/// performs the same IEEE operations as code written for the concrete type.
pub trait Float:
    sealed::Sealed
    + Copy
    + Debug
    + Display
    + Default
    + PartialOrd
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + serde::Serialize
    + serde::de::DeserializeOwned
    + rand::distr::uniform::SampleUniform
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// `v as Self` (rounds to nearest).
    fn from_f64(v: f64) -> Self;
    /// `n as Self`.
    fn from_usize(n: usize) -> Self;
    /// `self as f64`.
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `e^self`.
    fn exp(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// `ln(1 + self)`, accurate near 0 (`torch.log1p`).
    fn ln_1p(self) -> Self;
    /// IEEE minimum (`f32::min`).
    fn min(self, other: Self) -> Self;
    /// Machine epsilon (`torch.finfo(dtype).eps`).
    const EPSILON: Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// IEEE maximum (`f32::max`: a NaN operand yields the other one).
    fn max(self, other: Self) -> Self;
    /// Sign (`f32::signum`).
    fn signum(self) -> Self;
    /// Integer power (`f32::powi`).
    fn powi(self, n: i32) -> Self;
    /// Whether the value is finite.
    fn is_finite(self) -> bool;
    /// `dst (=|+=) a · b` through faer's gemm, sequential (`Par::Seq`): `dst` is `[rows, cols]`
    /// row-major.
    fn gemm(dst: &mut [Self], a: MatRef<'_, Self>, b: MatRef<'_, Self>, accum: Accum);
    /// `x ← tanh(x)` elementwise (an activation): `f64` through libm, `f32` through
    /// [`crate::vmath`]'s vectorised polynomial (a few ulp).
    fn tanh_slice(x: &mut [Self]);
    /// `x ← α (eˣ − 1)` where `x ≤ 0` (ELU), elementwise: `f64` as `α (exp(x) − 1)` through
    /// libm, `f32` as `α expm1(x)` through [`crate::vmath`].
    fn elu_slice(x: &mut [Self], alpha: Self);
}

macro_rules! impl_float {
    ($t:ty, $tanh:path, $elu:path) => {
        impl Float for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            #[inline(always)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn from_usize(n: usize) -> Self {
                n as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline(always)]
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline(always)]
            fn ln_1p(self) -> Self {
                <$t>::ln_1p(self)
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            const EPSILON: Self = <$t>::EPSILON;
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline(always)]
            fn signum(self) -> Self {
                <$t>::signum(self)
            }
            #[inline(always)]
            fn powi(self, n: i32) -> Self {
                <$t>::powi(self, n)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn gemm(dst: &mut [Self], a: MatRef<'_, Self>, b: MatRef<'_, Self>, accum: Accum) {
                let d = MatMut::from_row_major_slice_mut(dst, a.nrows(), b.ncols());
                matmul(d, accum, a, b, 1.0 as $t, Par::Seq);
                clear_simd_upper();
            }
            #[inline]
            fn tanh_slice(x: &mut [Self]) {
                $tanh(x)
            }
            #[inline]
            fn elu_slice(x: &mut [Self], alpha: Self) {
                $elu(x, alpha)
            }
        }
    };
}
impl_float!(
    f32,
    crate::vmath::tanh_slice_f32,
    crate::vmath::elu_slice_f32
);
impl_float!(f64, tanh_slice_libm, elu_slice_libm);

fn tanh_slice_libm(x: &mut [f64]) {
    x.iter_mut().for_each(|v| *v = v.tanh());
}

fn elu_slice_libm(x: &mut [f64], alpha: f64) {
    x.iter_mut().for_each(|v| {
        if *v <= 0.0 {
            *v = alpha * (v.exp() - 1.0);
        }
    });
}

pub(crate) use crate::vmath::clear_simd_upper;

/// Runs the body of an elementwise kernel compiled for AVX2 when the CPU has it (detected at run
/// time), else for the baseline target (AVX-512 target features need Rust 1.89, above the
/// workspace's MSRV). `$body` is a generic
/// `fn<T: Float>(args)` marked `#[inline(always)]`, so each variant inlines its own copy; the
/// operations are the same IEEE ones in every variant (Rust never contracts to FMA), so all
/// compute the same bits.
macro_rules! dispatch_wide {
    ($body:ident::<$t:ty>($($arg:expr),* $(,)?) with ($($p:ident : $pt:ty),* $(,)?)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2<T: $crate::Float>($($p: $pt),*) {
                $body::<T>($($p),*)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (detected).
                unsafe { avx2::<$t>($($arg),*) };
                $crate::float::clear_simd_upper();
            } else {
                $body::<$t>($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $body::<$t>($($arg),*)
        }
    }};
}
pub(crate) use dispatch_wide;

/// `x` (`[rows, cols]` row-major) as a faer matrix view.
#[inline]
pub(crate) fn mat<T: Float>(x: &[T], rows: usize, cols: usize) -> MatRef<'_, T> {
    MatRef::from_row_major_slice(x, rows, cols)
}
