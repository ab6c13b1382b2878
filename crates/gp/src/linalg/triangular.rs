//! Triangular solves, log-determinant, and thin matmul wrappers (all `Par::Seq`).

use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Clears the upper halves of the SIMD registers (`vzeroupper`) when the CPU has AVX.
///
/// faer's AVX / AVX-512 kernels return with dirty upper register state; on this workplace's
/// Xeon (AVX-512) every later non-VEX SSE instruction — all scalar `f64` code built for the
/// baseline x86-64 target, e.g. `f64::exp` loops — then pays a transition penalty: measured 25×
/// slower (an `exp` over a 2000×2000 matrix: 1.3 s instead of 52 ms). Every wrapper in this
/// module calls it after faer returns; code that calls faer directly should do the same before a
/// scalar-heavy loop. A no-op elsewhere.
#[inline]
pub fn clear_simd_upper() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked at run time), which is all vzeroupper needs.
            unsafe { vzeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn vzeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
}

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
}
