//! Blocked reverse-mode Cholesky (I. Murray 2016, "Differentiation of the Cholesky
//! decomposition", arXiv:1602.07527, algorithm `chol_blocked_rev`), written on faer level-3
//! kernels with `Par::Seq`.
//!
//! The symbolic formula `L⁻ᵀ Φ(Lᵀ L̄) L⁻¹`, which costs
//! two dense `n × n` triangular solves (≈ 2n³ flops). The blocked algorithm below reverses the
//! left-looking blocked factorisation block by block and costs ≈ 2n³/3 flops, the price of
//! about two forward factorisations; at the SVGP's n = M = 512 that is the difference between
//! ≈ 6 ms and ≈ 2 ms. [`crate::linalg::cholesky_backward`] is built on it.
//!
//! Convention (Murray's): on entry `abar` holds `L̄ = ∂f/∂L` in its lower triangle; on exit its
//! lower triangle holds `Ā` with `df = Σ_{i ≥ j} Ā_ij dK_ij`, i.e. the gradient with respect to
//! the lower-triangle entries of `K` read as independent numbers. The strict upper triangle of
//! `abar` is ignored on entry and zero on exit. The symmetric `∂f/∂K` (what
//! [`crate::kernels::Kernel::backward`] wants) is `½(Ā + Āᵀ)` off the diagonal and `Ā_ii` on
//! it: see [`lower_grad_to_symmetric`].

use super::dispatch::clear_simd_upper as clear_upper_simd;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{matmul as tri_matmul, BlockStructure};
use faer::linalg::triangular_solve::solve_upper_triangular_in_place;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Block size of the reverse sweep.
const BLOCK: usize = 64;

/// In-place blocked reverse of `L = chol(K)`; see the module docs for the convention.
/// `l` is the lower-triangular factor (its strict upper triangle is not read).
pub fn cholesky_rev_in_place(l: MatRef<'_, f64>, mut abar: MatMut<'_, f64>, tmp: &mut Mat<f64>) {
    let n = l.nrows();
    debug_assert_eq!(abar.nrows(), n);
    debug_assert_eq!(abar.ncols(), n);
    for j in 1..n {
        abar.rb_mut().col_mut(j).subrows_mut(0, j).fill(0.0);
    }
    cholesky_rev_upper_zero(l, abar, tmp);
}

/// [`cholesky_rev_in_place`] for an `abar` whose strict upper triangle is already zero (it stays
/// zero): skips clearing it.
pub(crate) fn cholesky_rev_upper_zero(
    l: MatRef<'_, f64>,
    mut abar: MatMut<'_, f64>,
    tmp: &mut Mat<f64>,
) {
    let n = l.nrows();
    debug_assert_eq!(abar.nrows(), n);
    debug_assert_eq!(abar.ncols(), n);
    if tmp.nrows() < BLOCK || tmp.ncols() < BLOCK {
        *tmp = Mat::zeros(BLOCK, BLOCK);
    }
    let nblocks = n.div_ceil(BLOCK);
    for blk in (0..nblocks).rev() {
        let j = blk * BLOCK;
        let k = (j + BLOCK).min(n);
        let nb = k - j;
        let r = l.submatrix(j, 0, nb, j);
        let d = l.submatrix(j, j, nb, nb);
        let b = l.submatrix(k, 0, n - k, j);
        let c = l.submatrix(k, j, n - k, nb);

        let (top, bot) = abar.rb_mut().split_at_row_mut(k);
        let (rbar, rest) = top.subrows_mut(j, nb).split_at_col_mut(j);
        let mut rbar = rbar;
        let mut dbar = rest.subcols_mut(0, nb);
        let (bbar, rest) = bot.split_at_col_mut(j);
        let mut bbar = bbar;
        let mut cbar = rest.subcols_mut(0, nb);

        if n > k {
            // C̄ ← C̄ D⁻¹  (solve X D = C̄  ⇔  Dᵀ Xᵀ = C̄ᵀ)
            solve_upper_triangular_in_place(d.transpose(), cbar.rb_mut().transpose_mut(), Par::Seq);
            clear_upper_simd();
            // B̄ −= C̄ R
            if j > 0 {
                matmul(bbar.rb_mut(), Accum::Add, cbar.rb(), r, -1.0, Par::Seq);
                clear_upper_simd();
            }
            // D̄ −= tril(C̄ᵀ C)
            tri_matmul(
                dbar.rb_mut(),
                BlockStructure::TriangularLower,
                Accum::Add,
                cbar.rb().transpose(),
                BlockStructure::Rectangular,
                c,
                BlockStructure::Rectangular,
                -1.0,
                Par::Seq,
            );
            clear_upper_simd();
        }
        // diagonal block: symbolic formula on nb × nb
        diag_block_rev(d, dbar.rb_mut(), tmp);
        if j > 0 {
            // R̄ −= C̄ᵀ B + (D̄ + D̄ᵀ) R
            if n > k {
                matmul(
                    rbar.rb_mut(),
                    Accum::Add,
                    cbar.rb().transpose(),
                    b,
                    -1.0,
                    Par::Seq,
                );
                clear_upper_simd();
            }
            let mut e = tmp.submatrix_mut(0, 0, nb, nb);
            for q in 0..nb {
                for p in 0..nb {
                    e[(p, q)] = if p > q {
                        dbar[(p, q)]
                    } else if p < q {
                        dbar[(q, p)]
                    } else {
                        2.0 * dbar[(p, p)]
                    };
                }
            }
            matmul(rbar.rb_mut(), Accum::Add, e.rb(), r, -1.0, Par::Seq);
            clear_upper_simd();
        }
    }
}

/// Reverse of the Cholesky of one diagonal block (`d` lower, `dbar` lower on entry and exit),
/// with the symbolic formula `G = D⁻ᵀ Φ(Dᵀ D̄) D⁻¹`, `Ā = tril(G + Gᵀ) − diag(G)`.
fn diag_block_rev(d: MatRef<'_, f64>, mut dbar: MatMut<'_, f64>, tmp: &mut Mat<f64>) {
    let nb = d.nrows();
    let mut p = tmp.submatrix_mut(0, 0, nb, nb);
    // P = Dᵀ tril(D̄)
    tri_matmul(
        p.rb_mut(),
        BlockStructure::Rectangular,
        Accum::Replace,
        d.transpose(),
        BlockStructure::TriangularUpper,
        dbar.rb(),
        BlockStructure::TriangularLower,
        1.0,
        Par::Seq,
    );
    clear_upper_simd();
    // Φ(P): lower triangle, halved diagonal
    for q in 0..nb {
        for i in 0..q {
            p[(i, q)] = 0.0;
        }
        p[(q, q)] *= 0.5;
    }
    // G = D⁻ᵀ Φ D⁻¹: X = D⁻ᵀ Φ, then Gᵀ = D⁻ᵀ Xᵀ
    solve_upper_triangular_in_place(d.transpose(), p.rb_mut(), Par::Seq);
    clear_upper_simd();
    solve_upper_triangular_in_place(d.transpose(), p.rb_mut().transpose_mut(), Par::Seq);
    clear_upper_simd();
    for q in 0..nb {
        for i in q..nb {
            dbar[(i, q)] = if i == q {
                p[(q, q)]
            } else {
                p[(i, q)] + p[(q, i)]
            };
        }
    }
}

/// Turns Murray's lower-triangle gradient `Ā` (in place) into the symmetric `∂f/∂K`:
/// off-diagonal entries halved and mirrored, diagonal kept.
pub fn lower_grad_to_symmetric(mut a: MatMut<'_, f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = 0.5 * a[(i, j)];
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{cholesky, mm_nt, solve_lower_transpose_in_place};

    /// The unblocked symbolic formula `K̄ = L⁻ᵀ Φ(Lᵀ L̄) L⁻¹` (PyTorch's `cholesky_backward`),
    /// symmetrised: the independent reference for the blocked sweep.
    fn symbolic_reference(l: MatRef<'_, f64>, lbar: MatRef<'_, f64>) -> Mat<f64> {
        let n = l.nrows();
        let gl = Mat::from_fn(n, n, |i, j| if i >= j { lbar[(i, j)] } else { 0.0 });
        let p = l.transpose() * gl.as_ref();
        let mut s = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => 0.5 * p[(i, i)],
            std::cmp::Ordering::Greater => 0.5 * p[(i, j)],
            std::cmp::Ordering::Less => 0.5 * p[(j, i)],
        });
        solve_lower_transpose_in_place(l, s.as_mut());
        let mut t = s.transpose().to_owned();
        solve_lower_transpose_in_place(l, t.as_mut());
        Mat::from_fn(n, n, |i, j| 0.5 * (t[(i, j)] + t[(j, i)]))
    }

    fn spd(n: usize) -> Mat<f64> {
        let a = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let mut k = mm_nt(a.as_ref(), a.as_ref());
        for i in 0..n {
            k[(i, i)] += 1.0;
        }
        k
    }

    #[test]
    fn blocked_rev_matches_symbolic_formula() {
        for &n in &[1usize, 5, 64, 65, 150, 200, 300] {
            let k = spd(n);
            let (l, _) = cholesky(k.as_ref()).unwrap();
            let lbar = Mat::from_fn(n, n, |i, j| {
                if i >= j {
                    ((i * 3 + j * 5) as f64).sin()
                } else {
                    7.0
                }
            });
            let reference = symbolic_reference(l.as_ref(), lbar.as_ref());
            let mut a = lbar.clone();
            let mut tmp = Mat::zeros(0, 0);
            cholesky_rev_in_place(l.as_ref(), a.as_mut(), &mut tmp);
            lower_grad_to_symmetric(a.as_mut());
            let mut err: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for j in 0..n {
                for i in 0..n {
                    err = err.max((a[(i, j)] - reference[(i, j)]).abs());
                    scale = scale.max(reference[(i, j)].abs());
                }
            }
            assert!(
                err <= 1e-10 * scale.max(1.0),
                "n = {n}: max error {err} (scale {scale})"
            );
        }
    }
}
