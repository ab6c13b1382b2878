//! A fused fast path for the SVGP's default kernel, the squared exponential with ARD
//! lengthscales and a variance (`Scale(SquaredExponential)` or `SquaredExponential` with its own
//! variance): the forward pass keeps `K`, and the reverse pass works from `W = K̄ ∘ K` only (no
//! second evaluation of the exponentials, no explicit transposes), consuming the Cholesky
//! reverse's lower-triangle gradient directly for `Kzz`. The generic [`Kernel::backward`] path is
//! used for every other kernel; both give the same numbers (tested).
//!
//! For `k(a, b) = σ² exp(−½ Σ_d (a_d − b_d)²/ℓ_d²)` and `W = G ∘ K` (`G = ∂L/∂K`), with row sums
//! `r = W 1`, column sums `c = Wᵀ 1`:
//! `∂L/∂σ² = Σ W / σ²`, `∂L/∂ℓ_d = Σ_ij W_ij (a_id − b_jd)² / ℓ_d³`,
//! `∂L/∂a_id = −(a_id r_i − (W b)_id)/ℓ_d²`, `∂L/∂b_jd = ((Wᵀ a)_jd − b_jd c_j)/ℓ_d²`.
//! Parameters are softplus-transformed (the crate's kernels all use softplus).

#![allow(clippy::needless_range_loop)] // index loops read closest to the formulas

use crate::linalg::clear_simd_upper as clear_upper_simd;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::kernels::{Kernel, KernelSpec};
use crate::optim::sigmoid;

/// The recognised SE kernel: values and where its parameters sit in `Kernel::params`.
#[derive(Debug, Clone)]
pub struct FastSe {
    var: f64,
    ls: Vec<f64>,
    /// (index of θ_var, dσ²/dθ_var), if the kernel has a variance parameter.
    var_param: Option<(usize, f64)>,
    /// index of θ_ℓ[0]; then dℓ_d/dθ_ℓd.
    ls_start: usize,
    dls: Vec<f64>,
}

impl FastSe {
    /// Recognises `Scale(SquaredExponential)` and `SquaredExponential` from the kernel's spec.
    pub fn detect(kernel: &dyn Kernel) -> Option<FastSe> {
        let theta = kernel.params();
        match kernel.spec() {
            KernelSpec::Scale { variance, inner } => match *inner {
                KernelSpec::SquaredExponential {
                    lengthscales,
                    variance: None,
                } => {
                    let d = lengthscales.len();
                    if theta.len() != d + 1 {
                        return None;
                    }
                    Some(FastSe {
                        var: variance,
                        dls: (0..d).map(|k| sigmoid(theta[1 + k])).collect(),
                        ls: lengthscales,
                        var_param: Some((0, sigmoid(theta[0]))),
                        ls_start: 1,
                    })
                }
                _ => None,
            },
            KernelSpec::SquaredExponential {
                lengthscales,
                variance,
            } => {
                let d = lengthscales.len();
                if theta.len() != d + usize::from(variance.is_some()) {
                    return None;
                }
                Some(FastSe {
                    var: variance.unwrap_or(1.0),
                    dls: (0..d).map(|k| sigmoid(theta[k])).collect(),
                    ls: lengthscales,
                    var_param: variance.map(|_| (d, sigmoid(theta[d]))),
                    ls_start: 0,
                })
            }
            _ => None,
        }
    }

    fn scaled(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let mut s = Mat::zeros(x.nrows(), x.ncols());
        for d in 0..x.ncols() {
            let inv = 1.0 / self.ls[d];
            let src = x.col(d);
            for (i, v) in s.col_as_slice_mut(d).iter_mut().enumerate() {
                *v = src[i] * inv;
            }
        }
        s
    }

    /// `out = k(a, b)` (`[Na, Nb]`, resized as needed).
    pub fn k(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>, out: &mut Mat<f64>) {
        let (na, nb) = (a.nrows(), b.nrows());
        if out.nrows() != na || out.ncols() != nb {
            *out = Mat::zeros(na, nb);
        }
        let sa = self.scaled(a);
        let sb = self.scaled(b);
        let norm = |m: &Mat<f64>| -> Vec<f64> {
            let mut v = vec![0.0; m.nrows()];
            for d in 0..m.ncols() {
                for (i, x) in m.col_as_slice(d).iter().enumerate() {
                    v[i] += x * x;
                }
            }
            v
        };
        let (na2, nb2) = (norm(&sa), norm(&sb));
        matmul(
            out.as_mut(),
            Accum::Replace,
            sa.as_ref(),
            sb.as_ref().transpose(),
            1.0,
            Par::Seq,
        );
        clear_upper_simd();
        let var = self.var;
        for j in 0..nb {
            let bj = nb2[j];
            for (i, v) in out.col_as_slice_mut(j).iter_mut().enumerate() {
                // −½ r² = a·b − ½|a|² − ½|b|²
                let e = (*v - 0.5 * (na2[i] + bj)).min(0.0);
                *v = var * e.exp();
            }
        }
    }

    /// `out = k(z, z)` on and below the diagonal only (the strict upper triangle is set to 0):
    /// half the exponentials of [`FastSe::k`]; the Cholesky and its reverse read only the lower
    /// triangle.
    pub fn k_sym_lower(&self, z: MatRef<'_, f64>, out: &mut Mat<f64>) {
        let m = z.nrows();
        if out.nrows() != m || out.ncols() != m {
            *out = Mat::zeros(m, m);
        }
        let sz = self.scaled(z);
        let mut n2 = vec![0.0; m];
        for d in 0..sz.ncols() {
            for (i, x) in sz.col_as_slice(d).iter().enumerate() {
                n2[i] += x * x;
            }
        }
        matmul(
            out.as_mut(),
            Accum::Replace,
            sz.as_ref(),
            sz.as_ref().transpose(),
            1.0,
            Par::Seq,
        );
        clear_upper_simd();
        let var = self.var;
        for j in 0..m {
            let nj = n2[j];
            let col = out.col_as_slice_mut(j);
            col[..j].fill(0.0);
            for i in j..m {
                let e = (col[i] - 0.5 * (n2[i] + nj)).min(0.0);
                col[i] = var * e.exp();
            }
            col[j] = var;
        }
    }

    fn finish_params(&self, sum_w: f64, ls_sums: &[f64], grad: &mut [f64]) {
        if let Some((iv, dv)) = self.var_param {
            grad[iv] += sum_w / self.var * dv;
        }
        for (d, s) in ls_sums.iter().enumerate() {
            let l = self.ls[d];
            grad[self.ls_start + d] += s / (l * l * l) * self.dls[d];
        }
    }

    /// Reverse through `K = k(a, b)` given `G = ∂L/∂K` and `K`; adds into `grad` (the kernel's
    /// unconstrained parameters) and into `da`, `db` when given. `w` is scratch.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        k: MatRef<'_, f64>,
        grad: &mut [f64],
        da: Option<MatMut<'_, f64>>,
        db: Option<MatMut<'_, f64>>,
        w: &mut Mat<f64>,
    ) {
        let (na, nb, dim) = (a.nrows(), b.nrows(), a.ncols());
        if w.nrows() != na || w.ncols() != nb {
            *w = Mat::zeros(na, nb);
        }
        let mut r = vec![0.0; na];
        let mut c = vec![0.0; nb];
        let mut sum = 0.0;
        for j in 0..nb {
            let gc = g.col(j);
            let kc = k.col(j);
            let wc = w.col_as_slice_mut(j);
            let mut cj = 0.0;
            for i in 0..na {
                let v = gc[i] * kc[i];
                wc[i] = v;
                r[i] += v;
                cj += v;
            }
            c[j] = cj;
            sum += cj;
        }
        let mut wb = Mat::<f64>::zeros(na, dim);
        matmul(wb.as_mut(), Accum::Replace, w.as_ref(), b, 1.0, Par::Seq);
        clear_upper_simd();
        let mut wta = Mat::<f64>::zeros(nb, dim);
        matmul(
            wta.as_mut(),
            Accum::Replace,
            w.as_ref().transpose(),
            a,
            1.0,
            Par::Seq,
        );
        clear_upper_simd();
        let mut ls_sums = vec![0.0; dim];
        for d in 0..dim {
            let (ac, bc) = (a.col(d), b.col(d));
            let mut s = 0.0;
            for i in 0..na {
                s += ac[i] * ac[i] * r[i] - 2.0 * ac[i] * wb[(i, d)];
            }
            for j in 0..nb {
                s += bc[j] * bc[j] * c[j];
            }
            ls_sums[d] = s;
        }
        self.finish_params(sum, &ls_sums, grad);
        if let Some(mut da) = da {
            for d in 0..dim {
                let il2 = 1.0 / (self.ls[d] * self.ls[d]);
                let ac = a.col(d);
                for i in 0..na {
                    da[(i, d)] -= (ac[i] * r[i] - wb[(i, d)]) * il2;
                }
            }
        }
        if let Some(mut db) = db {
            for d in 0..dim {
                let il2 = 1.0 / (self.ls[d] * self.ls[d]);
                let bc = b.col(d);
                for j in 0..nb {
                    db[(j, d)] += (wta[(j, d)] - bc[j] * c[j]) * il2;
                }
            }
        }
    }

    /// Reverse through `K = k(z, z)` given Murray's lower-triangle gradient `abar` (strict upper
    /// triangle zero: `dL = Σ_{i≥j} Ā_ij dK_ij`) and `K`; adds `∂L/∂θ` and `∂L/∂z` (both
    /// arguments). `p` is scratch.
    pub fn backward_sym_lower(
        &self,
        z: MatRef<'_, f64>,
        abar: MatRef<'_, f64>,
        k: MatRef<'_, f64>,
        grad: &mut [f64],
        mut dz: MatMut<'_, f64>,
        p: &mut Mat<f64>,
    ) {
        // the symmetric gradient is ½(P + Pᵀ) with P = Ā ∘ K (lower): W = that ∘ K
        let (m, dim) = (z.nrows(), z.ncols());
        if p.nrows() != m || p.ncols() != m {
            *p = Mat::zeros(m, m);
        }
        let mut rs = vec![0.0; m]; // P 1
        let mut cs = vec![0.0; m]; // Pᵀ 1
        let mut sum = 0.0;
        for j in 0..m {
            let ac = abar.col(j);
            let kc = k.col(j);
            let pc = p.col_as_slice_mut(j);
            pc[..j].fill(0.0);
            let mut cj = 0.0;
            for i in j..m {
                let v = ac[i] * kc[i];
                pc[i] = v;
                rs[i] += v;
                cj += v;
            }
            cs[j] = cj;
            sum += cj;
        }
        // W Z = ½(P Z + Pᵀ Z), r = ½(P1 + Pᵀ1)
        let mut wz = Mat::<f64>::zeros(m, dim);
        matmul(wz.as_mut(), Accum::Replace, p.as_ref(), z, 0.5, Par::Seq);
        clear_upper_simd();
        matmul(
            wz.as_mut(),
            Accum::Add,
            p.as_ref().transpose(),
            z,
            0.5,
            Par::Seq,
        );
        clear_upper_simd();
        let r: Vec<f64> = (0..m).map(|i| 0.5 * (rs[i] + cs[i])).collect();
        let mut ls_sums = vec![0.0; dim];
        for d in 0..dim {
            let zc = z.col(d);
            let mut s = 0.0;
            for i in 0..m {
                s += 2.0 * (zc[i] * zc[i] * r[i] - zc[i] * wz[(i, d)]);
            }
            ls_sums[d] = s;
        }
        self.finish_params(sum, &ls_sums, grad);
        for d in 0..dim {
            let il2 = 1.0 / (self.ls[d] * self.ls[d]);
            let zc = z.col(d);
            for i in 0..m {
                dz[(i, d)] -= 2.0 * (zc[i] * r[i] - wz[(i, d)]) * il2;
            }
        }
    }
}
