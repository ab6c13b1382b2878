//! Small dense helpers on top of faer (single-threaded): Cholesky without jitter (the M-steps
//! decide what to do on failure, as the CoRL 2022 code does), an escalating-jitter Cholesky for
//! prior and shifted covariances, and a few products that the hot sampling loops need without
//! allocating.

use faer::{Mat, MatRef, Side};

/// Lower Cholesky factor of a symmetric matrix, or `None` when it is not positive definite
/// (or contains non-finite values).
pub fn cholesky(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    for j in 0..n {
        for i in j..n {
            if !a[(i, j)].is_finite() {
                return None;
            }
        }
    }
    let llt = a.llt(Side::Lower).ok()?;
    let l = llt.L().to_owned();
    // faer's LLᵀ accepts tiny positive pivots; reject factors with a zero/non-finite diagonal.
    if (0..n).any(|i| !(l[(i, i)] > 0.0 && l[(i, i)].is_finite())) {
        return None;
    }
    Some(l)
}

/// Cholesky with an escalating absolute jitter `scale · {0, 1e-10, …, 1e-2}` (scale = mean
/// diagonal): returns the factor and the jitter that was added, or `None` if all rungs failed.
pub fn cholesky_jitter(a: MatRef<'_, f64>) -> Option<(Mat<f64>, f64)> {
    let n = a.nrows();
    let mut scale = (0..n).map(|i| a[(i, i)]).sum::<f64>() / n.max(1) as f64;
    if !(scale.is_finite() && scale > 0.0) {
        scale = 1.0;
    }
    for rel in [0.0, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2] {
        let mut b = a.to_owned();
        for i in 0..n {
            b[(i, i)] += rel * scale;
        }
        if let Some(l) = cholesky(b.as_ref()) {
            return Some((l, rel * scale));
        }
    }
    None
}

/// Solve `A X = B` given the lower factor `L` of `A` (in place on a copy of `b`).
pub fn chol_solve(l: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut x = b.to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, x.as_mut(), faer::Par::Seq);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        x.as_mut(),
        faer::Par::Seq,
    );
    x
}

/// Dense product `A B` of faer matrices.
pub fn mm(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    a * b
}

/// Symmetrise in place: `A ← (A + Aᵀ)/2`.
pub fn symmetrize(a: &mut Mat<f64>) {
    let n = a.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_solve_round_trip() {
        let a = Mat::from_fn(3, 3, |i, j| {
            if i == j {
                4.0
            } else {
                1.0 / (1.0 + (i + j) as f64)
            }
        });
        let l = cholesky(a.as_ref()).expect("pd");
        let llt = &l * l.transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((llt[(i, j)] - a[(i, j)]).abs() < 1e-12);
            }
        }
        let b = Mat::from_fn(3, 1, |i, _| i as f64 + 1.0);
        let x = chol_solve(l.as_ref(), b.as_ref());
        let ax = &a * &x;
        for i in 0..3 {
            assert!((ax[(i, 0)] - b[(i, 0)]).abs() < 1e-12);
        }
        let bad = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(cholesky(bad.as_ref()).is_none());
    }
}
