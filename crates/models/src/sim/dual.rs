//! Forward-mode automatic differentiation: dual numbers with a fixed-size derivative array, and
//! the [`Scalar`] trait the plants' equations are written against once, generically.
//!
//! A [`Dual<N>`] carries a value `v` and `N` directional derivatives `d` (the "ε" parts of
//! Clifford's dual numbers, `x + ε·d`, `ε² = 0`; Griewank & Walther, *Evaluating Derivatives*,
//! 2nd ed., SIAM 2008, ch. 3, forward mode with vector tangents). Every operation works on a
//! stack array `[f64; N]`: no heap allocation per operation. Seeding direction `k` of an input
//! with 1 ([`Dual::variable`]) and evaluating the plant's equations with duals gives, in `d[k]`
//! of each output, the output's partial derivative with respect to that input — all
//! `d_θ + d_s + d_a` columns of the step's Jacobians in one pass.
//!
//! [`Scalar`] is implemented for `f64` (the plain step) and for [`Dual<N>`] (the step with
//! Jacobians), so `Simulator::step` and `Simulator::step_jacobians` run the same equations.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The number of derivative directions the simulators seed: enough for `d_θ + d_s + d_a` of
/// every plant (furuta: 5 + 4 + 1 = 10).
pub const JET: usize = 12;

/// A dual number `v + Σ_k d[k] ε_k` with `N` derivative directions (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub v: f64,
    /// The derivatives with respect to the `N` seeded directions.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant (all derivatives zero).
    #[inline]
    pub fn constant(v: f64) -> Self {
        Self { v, d: [0.0; N] }
    }

    /// An independent variable: value `v`, derivative 1 in direction `k` (0 elsewhere). A `k`
    /// out of range gives a constant.
    #[inline]
    pub fn variable(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        if let Some(x) = d.get_mut(k) {
            *x = 1.0;
        }
        Self { v, d }
    }

    /// The chain rule for a unary function with value `fv` and derivative `df` at `self.v`.
    #[inline]
    fn chain(self, fv: f64, df: f64) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= df;
        }
        Self { v: fv, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a += b;
        }
        self
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a -= b;
        }
        self
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut d = [0.0; N];
        for ((x, a), b) in d.iter_mut().zip(self.d).zip(o.d) {
            *x = a * o.v + self.v * b;
        }
        Self { v: self.v * o.v, d }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let v = self.v / o.v;
        let mut d = [0.0; N];
        for ((x, a), b) in d.iter_mut().zip(self.d).zip(o.d) {
            *x = (a - v * b) / o.v;
        }
        Self { v, d }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

/// The number type the plants' equations are generic over: `f64` for a plain step,
/// [`Dual<N>`] for a step with derivatives. Only what rigid-body equations of motion need.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// A constant.
    fn cst(v: f64) -> Self;
    /// The value (the `f64` part).
    fn value(self) -> f64;
    /// `sin`.
    fn sin(self) -> Self;
    /// `cos`.
    fn cos(self) -> Self;
    /// `tanh`.
    fn tanh(self) -> Self;
    /// `self²`.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
    /// `self · c` for a constant `c`.
    #[inline]
    fn scale(self, c: f64) -> Self {
        self * Self::cst(c)
    }
    /// Clamp the value to `[lo, hi]`; a clamped result is a constant (derivative 0, the
    /// one-sided derivative of the clip where it is active).
    #[inline]
    fn clamp_value(self, lo: f64, hi: f64) -> Self {
        let v = self.value();
        if v < lo {
            Self::cst(lo)
        } else if v > hi {
            Self::cst(hi)
        } else {
            self
        }
    }
}

impl Scalar for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn value(self) -> f64 {
        self
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
}

impl<const N: usize> Scalar for Dual<N> {
    #[inline]
    fn cst(v: f64) -> Self {
        Self::constant(v)
    }
    #[inline]
    fn value(self) -> f64 {
        self.v
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s)
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_rules_match_calculus() {
        let x = Dual::<2>::variable(0.7, 0);
        let y = Dual::<2>::variable(-1.3, 1);
        let f = (x * y + x.sin()) / (y.cos() + Dual::cst(2.0)) - x.tanh().sq();
        let (xv, yv) = (0.7f64, -1.3f64);
        let g = |x: f64, y: f64| (x * y + x.sin()) / (y.cos() + 2.0) - x.tanh().powi(2);
        assert!((f.v - g(xv, yv)).abs() < 1e-15);
        let h = 1e-6;
        let dx = (g(xv + h, yv) - g(xv - h, yv)) / (2.0 * h);
        let dy = (g(xv, yv + h) - g(xv, yv - h)) / (2.0 * h);
        assert!((f.d[0] - dx).abs() < 1e-8, "{} {dx}", f.d[0]);
        assert!((f.d[1] - dy).abs() < 1e-8, "{} {dy}", f.d[1]);
        let c = Dual::<2>::variable(5.0, 0).clamp_value(-1.0, 1.0);
        assert_eq!(c, Dual::constant(1.0));
        assert_eq!(Dual::<2>::variable(1.0, 7).d, [0.0, 0.0]);
    }
}
