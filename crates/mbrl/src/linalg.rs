//! Small dense linear algebra on row-major `Vec<f64>` matrices (the LQ problems here have a
//! handful of states, so plain loops beat a dependency).

/// `C = A B` with `A [n, k]`, `B [k, m]`.
pub fn matmul(a: &[f64], b: &[f64], n: usize, k: usize, m: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * m];
    for i in 0..n {
        for l in 0..k {
            let x = a[i * k + l];
            if x == 0.0 {
                continue;
            }
            for j in 0..m {
                c[i * m + j] += x * b[l * m + j];
            }
        }
    }
    c
}

/// `Aᵀ` of `A [n, m]` (`[m, n]`).
pub fn transpose(a: &[f64], n: usize, m: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * m];
    for i in 0..n {
        for j in 0..m {
            t[j * n + i] = a[i * m + j];
        }
    }
    t
}

/// The `n × n` identity.
pub fn eye(n: usize) -> Vec<f64> {
    let mut e = vec![0.0; n * n];
    for i in 0..n {
        e[i * n + i] = 1.0;
    }
    e
}

/// Lower Cholesky factor `L` (`A = L Lᵀ`) of a symmetric `A [n, n]`, `None` unless positive
/// definite.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    Some(l)
}

/// Solve `L Lᵀ X = B` for `B [n, m]` given the Cholesky factor `L`.
pub fn chol_solve(l: &[f64], n: usize, b: &[f64], m: usize) -> Vec<f64> {
    let mut x = b.to_vec();
    for c in 0..m {
        for i in 0..n {
            let mut s = x[i * m + c];
            for k in 0..i {
                s -= l[i * n + k] * x[k * m + c];
            }
            x[i * m + c] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i * m + c];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k * m + c];
            }
            x[i * m + c] = s / l[i * n + i];
        }
    }
    x
}

/// Solve `Lᵀ x = z` (back substitution) for one vector: `x ~ N(0, (L Lᵀ)⁻¹)` when `z` is
/// standard normal.
pub fn chol_back(l: &[f64], n: usize, z: &[f64]) -> Vec<f64> {
    let mut x = z.to_vec();
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    x
}

/// `log det A` from its Cholesky factor.
pub fn chol_logdet(l: &[f64], n: usize) -> f64 {
    (0..n).map(|i| 2.0 * l[i * n + i].ln()).sum()
}

/// Trace of `A [n, n]`.
pub fn trace(a: &[f64], n: usize) -> f64 {
    (0..n).map(|i| a[i * n + i]).sum()
}

/// `(A + Aᵀ) / 2`, in place.
pub fn symmetrize(a: &mut [f64], n: usize) {
    for i in 0..n {
        for j in 0..i {
            let m = 0.5 * (a[i * n + j] + a[j * n + i]);
            a[i * n + j] = m;
            a[j * n + i] = m;
        }
    }
}

/// Spectral radius bound by power iteration on `AᵀA`: the largest singular value is an upper
/// bound of the spectral radius; the spectral radius itself by `‖A^k‖^{1/k}`.
pub fn spectral_radius(a: &[f64], n: usize) -> f64 {
    // ‖A^k‖_F^{1/k} → ρ(A) as k → ∞; 64 squarings-free multiplications suffice here.
    let mut p = eye(n);
    let mut log_scale = 0.0;
    let k = 256;
    for _ in 0..k {
        p = matmul(&p, a, n, n, n);
        let norm = p.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return if norm == 0.0 { 0.0 } else { f64::INFINITY };
        }
        log_scale += norm.ln();
        p.iter_mut().for_each(|x| *x /= norm);
    }
    (log_scale / k as f64).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_radius() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let l = cholesky(&a, 2).unwrap();
        let x = chol_solve(&l, 2, &[1.0, 2.0], 1);
        let back = matmul(&a, &x, 2, 2, 1);
        assert!((back[0] - 1.0).abs() < 1e-12 && (back[1] - 2.0).abs() < 1e-12);
        assert!((chol_logdet(&l, 2) - 8f64.ln()).abs() < 1e-12);
        let r = spectral_radius(&[0.5, 1.0, 0.0, 0.9], 2);
        assert!((r - 0.9).abs() < 0.05, "{r}");
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }
}
