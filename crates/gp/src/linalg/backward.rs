//! Reverse-mode rules for the Cholesky factorisation and triangular solves.

use faer::{Mat, MatRef};

use super::{mm_nt, solve_lower_in_place, solve_lower_transpose_in_place};

/// Backward of `L = chol(K)` (Murray 2016; equal to PyTorch's `cholesky_backward`).
///
/// Given the factor `L` and `dL_bar = dL/dL` (only its lower triangle matters), returns the
/// *symmetric* `dL/dK` (`K̄ = L⁻ᵀ Φ(Lᵀ L̄) L⁻¹`, symmetrised), computed with the blocked reverse
/// sweep of `cholrev.rs` (≈ 2n³/3 flops instead of the ≈ 2n³ of two dense triangular
/// solves). Contracting the result with a symmetric perturbation `dK` gives the directional
/// derivative; for a kernel matrix whose entries `K_ij` and `K_ji` both depend on the same
/// inputs, pass it unchanged to [`crate::kernels::Kernel::backward`].
pub fn cholesky_backward(l: MatRef<'_, f64>, dl_bar: MatRef<'_, f64>) -> Mat<f64> {
    let n = l.nrows();
    let mut a = Mat::from_fn(n, n, |i, j| if i >= j { dl_bar[(i, j)] } else { 0.0 });
    let mut tmp = Mat::<f64>::zeros(0, 0);
    super::cholrev::cholesky_rev_in_place(l, a.as_mut(), &mut tmp);
    super::cholrev::lower_grad_to_symmetric(a.as_mut());
    a
}

/// Backward of `X = L⁻¹ B` (lower-triangular `L`). Given `L`, the solution `X` and `X̄`, returns
/// `(L̄, B̄)` with `B̄ = L⁻ᵀ X̄` and `L̄ = −tril(B̄ Xᵀ)`.
pub fn solve_lower_backward(
    l: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
    x_bar: MatRef<'_, f64>,
) -> (Mat<f64>, Mat<f64>) {
    let mut b_bar = x_bar.to_owned();
    solve_lower_transpose_in_place(l, b_bar.as_mut());
    let mut l_bar = mm_nt(b_bar.as_ref(), x);
    tril_neg(&mut l_bar);
    (l_bar, b_bar)
}

/// Backward of `X = L⁻ᵀ B` (solve `Lᵀ X = B`). Returns `(L̄, B̄)` with `B̄ = L⁻¹ X̄` and
/// `L̄ = −tril(X B̄ᵀ)`.
pub fn solve_lower_transpose_backward(
    l: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
    x_bar: MatRef<'_, f64>,
) -> (Mat<f64>, Mat<f64>) {
    let mut b_bar = x_bar.to_owned();
    solve_lower_in_place(l, b_bar.as_mut());
    let mut l_bar = mm_nt(x, b_bar.as_ref());
    tril_neg(&mut l_bar);
    (l_bar, b_bar)
}

fn tril_neg(m: &mut Mat<f64>) {
    let n = m.nrows();
    for j in 0..m.ncols() {
        for i in 0..n {
            m[(i, j)] = if i >= j { -m[(i, j)] } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{cholesky, mm};

    fn spd(n: usize) -> Mat<f64> {
        let a = Mat::from_fn(n, n, |i, j| {
            (((i * 5 + j * 3) % 7) as f64) / 7.0 - 0.3 + if i == j { 1.0 } else { 0.0 }
        });
        let mut k = mm_nt(a.as_ref(), a.as_ref());
        for i in 0..n {
            k[(i, i)] += 0.2;
        }
        k
    }

    /// Scalar test function of L: Σ W ∘ L for a fixed lower-triangular weight W.
    fn weights(n: usize) -> Mat<f64> {
        Mat::from_fn(n, n, |i, j| {
            if i >= j {
                ((i * 3 + j) as f64).cos()
            } else {
                0.0
            }
        })
    }

    fn f_of_k(k: &Mat<f64>, w: &Mat<f64>) -> f64 {
        let (l, _) = cholesky(k.as_ref()).unwrap();
        let mut s = 0.0;
        for j in 0..k.nrows() {
            for i in 0..k.nrows() {
                s += w[(i, j)] * l[(i, j)];
            }
        }
        s
    }

    #[test]
    fn cholesky_backward_matches_finite_differences() {
        let n = 5;
        let k = spd(n);
        let w = weights(n);
        let (l, _) = cholesky(k.as_ref()).unwrap();
        let g = cholesky_backward(l.as_ref(), w.as_ref());
        let h = 1e-6;
        for i in 0..n {
            for j in 0..=i {
                // symmetric perturbation
                let mut kp = k.clone();
                let mut km = k.clone();
                kp[(i, j)] += h;
                km[(i, j)] -= h;
                if i != j {
                    kp[(j, i)] += h;
                    km[(j, i)] -= h;
                }
                let fd = (f_of_k(&kp, &w) - f_of_k(&km, &w)) / (2.0 * h);
                let an = if i == j {
                    g[(i, i)]
                } else {
                    g[(i, j)] + g[(j, i)]
                };
                assert!(
                    (fd - an).abs() < 1e-7 * (1.0 + fd.abs()),
                    "({i},{j}) fd {fd} an {an}"
                );
                assert!((g[(i, j)] - g[(j, i)]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn solve_backward_matches_finite_differences() {
        let n = 4;
        let k = spd(n);
        let (l, _) = cholesky(k.as_ref()).unwrap();
        let b = Mat::from_fn(n, 3, |i, j| (i as f64 + 1.0) * 0.3 - j as f64 * 0.2);
        let wx = Mat::from_fn(n, 3, |i, j| ((i + 2 * j) as f64).sin());
        for transpose in [false, true] {
            let solve = |l: &Mat<f64>, b: &Mat<f64>| {
                let mut x = b.clone();
                if transpose {
                    solve_lower_transpose_in_place(l.as_ref(), x.as_mut());
                } else {
                    solve_lower_in_place(l.as_ref(), x.as_mut());
                }
                x
            };
            let f = |l: &Mat<f64>, b: &Mat<f64>| {
                let x = solve(l, b);
                let mut s = 0.0;
                for j in 0..3 {
                    for i in 0..n {
                        s += wx[(i, j)] * x[(i, j)];
                    }
                }
                s
            };
            let x = solve(&l, &b);
            let (lb, bb) = if transpose {
                solve_lower_transpose_backward(l.as_ref(), x.as_ref(), wx.as_ref())
            } else {
                solve_lower_backward(l.as_ref(), x.as_ref(), wx.as_ref())
            };
            let h = 1e-6;
            for i in 0..n {
                for j in 0..=i {
                    let mut lp = l.clone();
                    let mut lm = l.clone();
                    lp[(i, j)] += h;
                    lm[(i, j)] -= h;
                    let fd = (f(&lp, &b) - f(&lm, &b)) / (2.0 * h);
                    assert!(
                        (fd - lb[(i, j)]).abs() < 1e-7 * (1.0 + fd.abs()),
                        "L ({i},{j}) t={transpose}"
                    );
                }
                for j in 0..3 {
                    let mut bp = b.clone();
                    let mut bm = b.clone();
                    bp[(i, j)] += h;
                    bm[(i, j)] -= h;
                    let fd = (f(&l, &bp) - f(&l, &bm)) / (2.0 * h);
                    assert!(
                        (fd - bb[(i, j)]).abs() < 1e-7 * (1.0 + fd.abs()),
                        "B ({i},{j}) t={transpose}"
                    );
                }
            }
            // sanity: x consistent
            let _ = mm(l.as_ref(), x.as_ref());
        }
    }
}
