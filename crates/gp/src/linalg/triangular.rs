//! Triangular solves, log-determinant, and thin matmul wrappers (all `Par::Seq`). Each wrapper
//! clears the upper SIMD register state after faer returns ([`clear_simd_upper`]), so callers
//! need no care.

use super::dispatch::clear_simd_upper;
use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// `B ← L⁻¹ B` for lower-triangular `L` (only its lower triangle is read).
pub fn solve_lower_in_place(l: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_lower_triangular_in_place(l, b, Par::Seq);
    clear_simd_upper();
}

/// `B ← L⁻ᵀ B` for lower-triangular `L` (solves `Lᵀ X = B`).
pub fn solve_lower_transpose_in_place(l: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_upper_triangular_in_place(l.transpose(), b, Par::Seq);
    clear_simd_upper();
}

/// `B ← U⁻¹ B` for upper-triangular `U` (only its upper triangle is read).
pub(crate) fn solve_upper_in_place(u: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_upper_triangular_in_place(u, b, Par::Seq);
    clear_simd_upper();
}

/// faer's structured (triangular) matmul, `Par::Seq`:
/// `dst ← [dst +] alpha · lhs · rhs` where each operand's [`BlockStructure`] says which part is
/// read (or written, for `dst`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn tri_matmul(
    dst: MatMut<'_, f64>,
    dst_structure: BlockStructure,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    lhs_structure: BlockStructure,
    rhs: MatRef<'_, f64>,
    rhs_structure: BlockStructure,
    alpha: f64,
) {
    faer::linalg::matmul::triangular::matmul(
        dst,
        dst_structure,
        accum,
        lhs,
        lhs_structure,
        rhs,
        rhs_structure,
        alpha,
        Par::Seq,
    );
    clear_simd_upper();
}

/// `log det(L Lᵀ) = 2 Σ_i log L_ii`.
pub fn log_det_from_factor(l: MatRef<'_, f64>) -> f64 {
    let n = l.nrows().min(l.ncols());
    2.0 * (0..n).map(|i| l[(i, i)].ln()).sum::<f64>()
}

/// Copies the strict lower triangle of a square matrix onto its upper triangle.
pub fn symmetrize_from_lower(mut a: MatMut<'_, f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = a[(i, j)];
            a[(j, i)] = v;
        }
    }
}

/// Symmetrises a square matrix in place, `A ← (A + Aᵀ) / 2` (for covariances assembled as
/// differences of products, whose two triangles differ by rounding).
pub fn symmetrize(mut a: MatMut<'_, f64>) {
    let n = a.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// `dst ← beta·dst + alpha·lhs·rhs` (`Accum::Replace` ignores `dst`), single-threaded faer GEMM.
pub fn matmul(
    dst: MatMut<'_, f64>,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
) {
    faer::linalg::matmul::matmul(dst, accum, lhs, rhs, alpha, Par::Seq);
    clear_simd_upper();
}

/// `A B` as a new matrix.
pub fn mm(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0);
    out
}

/// `A Bᵀ` as a new matrix.
pub fn mm_nt(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.nrows());
    matmul(out.as_mut(), Accum::Replace, a, b.transpose(), 1.0);
    out
}

/// `Aᵀ B` as a new matrix.
pub fn mm_tn(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.ncols(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a.transpose(), b, 1.0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_invert_products() {
        let n = 6;
        let l = Mat::from_fn(n, n, |i, j| {
            if i > j {
                0.3 * ((i + 2 * j) as f64).sin()
            } else if i == j {
                1.0 + i as f64 * 0.1
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(n, 2, |i, j| (i as f64) - j as f64);
        let mut x = b.clone();
        solve_lower_in_place(l.as_ref(), x.as_mut());
        let lb = mm(l.as_ref(), x.as_ref());
        let mut y = b.clone();
        solve_lower_transpose_in_place(l.as_ref(), y.as_mut());
        let ltb = mm_tn(l.as_ref(), y.as_ref());
        for i in 0..n {
            for j in 0..2 {
                assert!((lb[(i, j)] - b[(i, j)]).abs() < 1e-12);
                assert!((ltb[(i, j)] - b[(i, j)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn symmetrize_averages_the_two_triangles() {
        let mut a = Mat::from_fn(3, 3, |i, j| (3 * i + j) as f64);
        symmetrize(a.as_mut());
        for i in 0..3 {
            for j in 0..3 {
                let want = 0.5 * ((3 * i + j) as f64 + (3 * j + i) as f64);
                assert_eq!(a[(i, j)], want);
            }
        }
    }
}
