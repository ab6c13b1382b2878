//! Cholesky factorisation `K = L Lᵀ` with a jitter ladder.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    cholesky_in_place, cholesky_in_place_scratch, LltRegularization,
};
use faer::{Mat, MatMut, MatRef, Par};

use crate::error::{GpError, Result};

/// Relative jitters tried in order: the first entry 0 means "no jitter". Each non-zero entry is
/// multiplied by the mean of the diagonal of `K` (or by 1 when that mean is not positive and
/// finite), so the jitter is scale-free: for a kernel with variance σ², jitter `1e-8` adds
/// `1e-8 σ²`. This follows GPyTorch's `psd_safe_cholesky` (which escalates ×10 per retry), over
/// the ladder 1e-8 → 1e-2.
pub const JITTER_LADDER: [f64; 8] = [0.0, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2];

/// A lower-triangular Cholesky factor `L` with `K + jitter I = L Lᵀ` (strict upper part zero).
#[derive(Debug, Clone)]
pub struct Cholesky {
    l: Mat<f64>,
    jitter: f64,
}

/// Factor `k` (symmetric, only the lower triangle is read) with the default [`JITTER_LADDER`].
/// Returns `(L, jitter)` where `jitter` is the *absolute* value that was added to the diagonal
/// (0 when none was needed), or [`GpError::NotPositiveDefinite`] when even the last rung fails.
pub fn cholesky(k: MatRef<'_, f64>) -> Result<(Mat<f64>, f64)> {
    let c = Cholesky::factor(k)?;
    Ok((c.l, c.jitter))
}

/// As [`cholesky`] with a custom ladder of relative jitters (scaled by the mean diagonal).
pub fn cholesky_with_ladder(k: MatRef<'_, f64>, ladder: &[f64]) -> Result<(Mat<f64>, f64)> {
    let c = Cholesky::factor_with_ladder(k, ladder)?;
    Ok((c.l, c.jitter))
}

/// Tries a plain in-place LLᵀ of `a` (lower triangle); `true` when all pivots are positive.
/// `buf` holds faer's `cholesky_in_place_scratch` for `a`'s size.
pub(crate) fn llt_in_place(mut a: MatMut<'_, f64>, buf: &mut MemBuffer) -> bool {
    let stack = MemStack::new(buf);
    let ok = cholesky_in_place(
        a.as_mut(),
        LltRegularization::default(),
        Par::Seq,
        stack,
        Default::default(),
    )
    .is_ok();
    super::dispatch::clear_simd_upper();
    ok
}

impl Cholesky {
    /// Factor with the default [`JITTER_LADDER`].
    pub fn factor(k: MatRef<'_, f64>) -> Result<Self> {
        Self::factor_with_ladder(k, &JITTER_LADDER)
    }

    /// Factor without any jitter: [`GpError::NotPositiveDefinite`] with `jitter: 0` when `k` is
    /// not (numerically) positive definite. For callers that have their own rule for a failed
    /// factorisation (control's M-steps keep the previous covariance, as the CoRL 2022 code
    /// does) and must not have a jittered factor substituted for it.
    pub fn factor_without_jitter(k: MatRef<'_, f64>) -> Result<Self> {
        Self::factor_with_ladder(k, &[0.0])
    }

    /// Factor with a custom ladder of relative jitters (see [`JITTER_LADDER`]).
    pub fn factor_with_ladder(k: MatRef<'_, f64>, ladder: &[f64]) -> Result<Self> {
        let n = k.nrows();
        if k.ncols() != n {
            return Err(GpError::ShapeMismatch {
                op: "cholesky",
                expected: format!("square matrix [{n}, {n}]"),
                got: format!("[{}, {}]", n, k.ncols()),
            });
        }
        let mut scale = 0.0;
        for i in 0..n {
            scale += k[(i, i)];
        }
        scale /= n.max(1) as f64;
        if !(scale.is_finite() && scale > 0.0) {
            scale = 1.0;
        }
        for j in 0..n {
            for i in j..n {
                if !k[(i, j)].is_finite() {
                    return Err(GpError::NonFinite {
                        what: "matrix passed to cholesky".into(),
                    });
                }
            }
        }
        let mut buf = MemBuffer::new(cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ));
        let mut l = Mat::<f64>::zeros(n, n);
        let mut last = 0.0;
        for &rel in ladder {
            let jitter = rel * scale;
            last = jitter;
            // copy the lower triangle (faer reads only it) and add the jitter
            for j in 0..n {
                let src = k.col(j);
                let dst = l.col_as_slice_mut(j);
                for i in j..n {
                    dst[i] = src[i];
                }
                dst[j] += jitter;
            }
            if llt_in_place(l.as_mut(), &mut buf) {
                for j in 0..n {
                    l.col_as_slice_mut(j)[..j].fill(0.0);
                }
                return Ok(Cholesky { l, jitter });
            }
        }
        Err(GpError::NotPositiveDefinite { jitter: last })
    }

    /// The lower-triangular factor `L`.
    pub fn l(&self) -> MatRef<'_, f64> {
        self.l.as_ref()
    }

    /// The absolute jitter that was added to the diagonal before factoring.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.l.nrows()
    }

    /// Consumes the factorisation, returning `L`.
    pub fn into_l(self) -> Mat<f64> {
        self.l
    }

    /// `log det(K + jitter I) = 2 Σ log L_ii`.
    pub fn log_det(&self) -> f64 {
        super::log_det_from_factor(self.l.as_ref())
    }

    /// `B ← L⁻¹ B`.
    pub fn solve_lower_in_place(&self, b: MatMut<'_, f64>) {
        super::solve_lower_in_place(self.l.as_ref(), b)
    }

    /// `B ← L⁻ᵀ B`.
    pub fn solve_lower_transpose_in_place(&self, b: MatMut<'_, f64>) {
        super::solve_lower_transpose_in_place(self.l.as_ref(), b)
    }

    /// `B ← K⁻¹ B = L⁻ᵀ L⁻¹ B`.
    pub fn solve_in_place(&self, mut b: MatMut<'_, f64>) {
        super::solve_lower_in_place(self.l.as_ref(), b.as_mut());
        super::solve_lower_transpose_in_place(self.l.as_ref(), b);
    }

    /// `K⁻¹ B` as a new matrix (`B` is `[n, m]`; see [`Cholesky::solve_in_place`]).
    pub fn solve(&self, b: MatRef<'_, f64>) -> Mat<f64> {
        let mut x = b.to_owned();
        self.solve_in_place(x.as_mut());
        x
    }

    /// `K⁻¹ b` for a vector.
    pub fn solve_vec(&self, b: &[f64]) -> Vec<f64> {
        let mut m = Mat::from_fn(b.len(), 1, |i, _| b[i]);
        self.solve_in_place(m.as_mut());
        m.col_as_slice(0).to_vec()
    }

    /// The full symmetric inverse `(K + jitter I)⁻¹`, via faer's `L⁻¹` then the triangular
    /// product `L⁻ᵀ L⁻¹` (≈ n³/3 + n³/3 flops, no general solve against the identity).
    pub fn inverse(&self) -> Mat<f64> {
        let n = self.dim();
        let mut out = Mat::<f64>::zeros(n, n);
        let mut buf = MemBuffer::new(
            faer::linalg::cholesky::llt::inverse::inverse_scratch::<f64>(n, Par::Seq),
        );
        let stack = MemStack::new(&mut buf);
        faer::linalg::cholesky::llt::inverse::inverse(
            out.as_mut(),
            self.l.as_ref(),
            Par::Seq,
            stack,
        );
        super::dispatch::clear_simd_upper();
        super::symmetrize_from_lower(out.as_mut());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> Mat<f64> {
        let a = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let mut k = super::super::mm_nt(a.as_ref(), a.as_ref());
        for i in 0..n {
            k[(i, i)] += 0.5;
        }
        k
    }

    #[test]
    fn factor_reconstructs_and_inverts() {
        let k = spd(9);
        let c = Cholesky::factor(k.as_ref()).unwrap();
        assert_eq!(c.jitter(), 0.0);
        let rec = super::super::mm_nt(c.l(), c.l());
        let inv = c.inverse();
        let id = super::super::mm(k.as_ref(), inv.as_ref());
        for i in 0..9 {
            for j in 0..9 {
                assert!((rec[(i, j)] - k[(i, j)]).abs() < 1e-12);
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((id[(i, j)] - e).abs() < 1e-10);
            }
        }
        // log det against the product of pivots
        let mut ld = 0.0;
        for i in 0..9 {
            ld += 2.0 * c.l()[(i, i)].ln();
        }
        assert!((c.log_det() - ld).abs() < 1e-12);
        let x = c.solve_vec(&[1.0; 9]);
        for i in 0..9 {
            let s: f64 = (0..9).map(|j| k[(i, j)] * x[j]).sum();
            assert!((s - 1.0).abs() < 1e-10);
        }
    }

    #[test]
    fn jitter_escalates_then_errors() {
        // rank-1 PSD matrix: needs jitter
        let v = [1.0, 2.0, 3.0];
        let k = Mat::from_fn(3, 3, |i, j| v[i] * v[j]);
        let c = Cholesky::factor(k.as_ref()).unwrap();
        assert!(c.jitter() > 0.0);
        // indefinite: fails with the last rung
        let k = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 3.0 });
        match Cholesky::factor(k.as_ref()) {
            Err(GpError::NotPositiveDefinite { jitter }) => assert!((jitter - 1e-2).abs() < 1e-15),
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
        let k = Mat::from_fn(2, 2, |_, _| f64::NAN);
        assert!(matches!(
            Cholesky::factor(k.as_ref()),
            Err(GpError::NonFinite { .. })
        ));
    }

    #[test]
    fn singular_psd_takes_the_first_nonzero_rung_and_no_jitter_refuses_it() {
        // all-ones (rank 1, mean diagonal 1): rung 0 fails, rung 1 (1e-8 · 1) succeeds
        let k = Mat::from_fn(3, 3, |_, _| 1.0);
        let c = Cholesky::factor(k.as_ref()).unwrap();
        assert_eq!(c.jitter(), JITTER_LADDER[1]);
        // the rung is relative to the mean diagonal
        let k4 = Mat::from_fn(3, 3, |_, _| 4.0);
        assert_eq!(Cholesky::factor(k4.as_ref()).unwrap().jitter(), 4.0 * 1e-8);
        match Cholesky::factor_without_jitter(k.as_ref()) {
            Err(GpError::NotPositiveDefinite { jitter }) => assert_eq!(jitter, 0.0),
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
        // on a positive definite matrix both give the same factor, bit for bit
        let k = spd(7);
        let a = Cholesky::factor(k.as_ref()).unwrap();
        let b = Cholesky::factor_without_jitter(k.as_ref()).unwrap();
        assert_eq!(b.jitter(), 0.0);
        assert_eq!(a.l(), b.l());
        let bad = Mat::from_fn(2, 2, |i, j| if i == j { f64::INFINITY } else { 0.0 });
        assert!(matches!(
            Cholesky::factor_without_jitter(bad.as_ref()),
            Err(GpError::NonFinite { .. })
        ));
    }

    #[test]
    fn solve_returns_k_inverse_b_for_several_columns() {
        let k = spd(6);
        let c = Cholesky::factor(k.as_ref()).unwrap();
        let b = Mat::from_fn(6, 3, |i, j| (i as f64 - 2.0) * (j as f64 + 1.0) + 0.5);
        let x = c.solve(b.as_ref());
        let kx = super::super::mm(k.as_ref(), x.as_ref());
        for i in 0..6 {
            for j in 0..3 {
                assert!((kx[(i, j)] - b[(i, j)]).abs() < 1e-10);
            }
        }
        // the same numbers as the in-place solve
        let mut y = b.clone();
        c.solve_in_place(y.as_mut());
        assert_eq!(x, y);
    }
}
