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

use crate::linalg::dispatch::multiversion;
use crate::linalg::simd::{dot8_many, se_column_from_dots, sum8};
use crate::linalg::{matmul, tri_matmul};
use faer::linalg::matmul::triangular::BlockStructure;
use faer::prelude::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef};

use crate::kernels::{Kernel, KernelSpec};
use crate::optim::sigmoid;

/// The recognised SE kernel: values and where its parameters sit in `Kernel::params`.
#[derive(Debug, Clone)]
pub(crate) struct FastSe {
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
        );
        let var = self.var;
        for j in 0..nb {
            let bj = nb2[j];
            // −½ r² = a·b − ½|a|² − ½|b|²
            se_column_from_dots(out.col_as_slice_mut(j), &na2, bj, var);
        }
    }

    /// `out = k(z, z)` on and below the diagonal only (the strict upper triangle is not written:
    /// it stays zero in a fresh matrix): half the exponentials and half the inner products of
    /// [`FastSe::k`]; the Cholesky and its reverse read only the lower triangle.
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
        tri_matmul(
            out.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            sz.as_ref(),
            BlockStructure::Rectangular,
            sz.as_ref().transpose(),
            BlockStructure::Rectangular,
            1.0,
        );
        let var = self.var;
        for j in 0..m {
            let nj = n2[j];
            let col = out.col_as_slice_mut(j);
            se_column_from_dots(&mut col[j..], &n2[j..], nj, var);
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
        let (g_o, k_o) = (
            g.try_as_col_major().is_none().then(|| g.to_owned()),
            k.try_as_col_major().is_none().then(|| k.to_owned()),
        );
        let g = g_o.as_ref().map_or(g, |x| x.as_ref());
        let k = k_o.as_ref().map_or(k, |x| x.as_ref());
        let (gc_major, kc_major) = (
            g.try_as_col_major().expect("column-major"),
            k.try_as_col_major().expect("column-major"),
        );
        for j in 0..nb {
            let cj = hadamard_column(
                gc_major.col(j).as_slice(),
                kc_major.col(j).as_slice(),
                w.col_as_slice_mut(j),
                &mut r,
            );
            c[j] = cj;
            sum += cj;
        }
        let mut wb = Mat::<f64>::zeros(na, dim);
        matmul(wb.as_mut(), Accum::Replace, w.as_ref(), b, 1.0);
        let mut wta = Mat::<f64>::zeros(nb, dim);
        matmul(wta.as_mut(), Accum::Replace, w.as_ref().transpose(), a, 1.0);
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
        // the symmetric gradient is ½(P + Pᵀ) with P = Ā ∘ K (lower): W = that ∘ K.
        // One pass over the lower triangle gives P 1, Pᵀ 1, P Z and Pᵀ Z (P is never stored).
        let (m, dim) = (z.nrows(), z.ncols());
        let own = |x: MatRef<'_, f64>| x.try_as_col_major().is_none().then(|| x.to_owned());
        let (abar_o, k_o, z_o) = (own(abar), own(k), own(z));
        let abar = abar_o.as_ref().map_or(abar, |x| x.as_ref());
        let k = k_o.as_ref().map_or(k, |x| x.as_ref());
        let z = z_o.as_ref().map_or(z, |x| x.as_ref());
        let (abar, k, z) = (
            abar.try_as_col_major().expect("column-major"),
            k.try_as_col_major().expect("column-major"),
            z.try_as_col_major().expect("column-major"),
        );
        if p.nrows() < m || p.ncols() < 1 + 2 * dim {
            *p = Mat::zeros(m, 1 + 2 * dim);
        }
        let mut rs = vec![0.0; m]; // P 1
        let mut cs = vec![0.0; m]; // Pᵀ 1
        let zcols: Vec<&[f64]> = (0..dim).map(|d| z.col(d).as_slice()).collect();
        let mut work = p.as_mut().subrows_mut(0, m);
        work.fill(0.0);
        let (mut v, rest) = work.split_at_col_mut(1);
        let (mut pz, mut ptz) = rest.split_at_col_mut(dim);
        let v = v
            .rb_mut()
            .col_mut(0)
            .try_as_col_major_mut()
            .expect("contiguous");
        let v = v.as_slice_mut();
        let mut pzc: Vec<&mut [f64]> = Vec::with_capacity(dim);
        for c in pz.rb_mut().col_iter_mut() {
            pzc.push(c.try_as_col_major_mut().expect("contiguous").as_slice_mut());
        }
        let mut ptzc: Vec<&mut [f64]> = Vec::with_capacity(dim);
        for c in ptz.rb_mut().col_iter_mut() {
            ptzc.push(c.try_as_col_major_mut().expect("contiguous").as_slice_mut());
        }
        let mut sum = 0.0;
        for j in 0..m {
            let cj = sym_lower_column(
                &abar.col(j).as_slice()[j..],
                &k.col(j).as_slice()[j..],
                &mut v[j..],
                &mut rs[j..],
                &zcols,
                j,
                &mut pzc,
                &mut ptzc,
            );
            cs[j] = cj;
            sum += cj;
        }
        // W Z = ½(P Z + Pᵀ Z), r = ½(P1 + Pᵀ1)
        let wz = Mat::<f64>::from_fn(m, dim, |i, d| 0.5 * pzc[d][i] + 0.5 * ptzc[d][i]);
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

multiversion! {
    /// One column `j` of the fused `Kzz` reverse: `v = Ā[j.., j] ∘ K[j.., j]`, `rs[j..] += v`,
    /// `(P Z)[j.., d] += v z_jd`, `(Pᵀ Z)[j, d] = v · z[j.., d]`; returns `Σ v` (`(Pᵀ 1)_j`).
    fn sym_lower_column(
        abar: &[f64],
        k: &[f64],
        v: &mut [f64],
        rs: &mut [f64],
        zcols: &[&[f64]],
        j: usize,
        pz: &mut [&mut [f64]],
        ptz: &mut [&mut [f64]],
    ) -> f64 {
        let n = abar.len();
        let (k, v, rs) = (&k[..n], &mut v[..n], &mut rs[..n]);
        for i in 0..n {
            let x = abar[i] * k[i];
            v[i] = x;
            rs[i] += x;
        }
        let ones_sum = sum8(v);
        for (d, zc) in zcols.iter().enumerate() {
            let zc = &zc[j..j + n];
            let zj = zc[0];
            let pzd = &mut pz[d][j..j + n];
            for i in 0..n {
                pzd[i] += v[i] * zj;
            }
        }
        let mut dots = [0.0f64; 8];
        for (c, chunk) in zcols.chunks(4).enumerate() {
            let out = &mut dots[..chunk.len()];
            dot8_many(v, chunk, j, out);
            for (q, &x) in out.iter().enumerate() {
                ptz[4 * c + q][j] = x;
            }
        }
        ones_sum
    }
}

multiversion! {
    /// `w = g ∘ k` (one column), `r += w`; returns `Σ w`.
    fn hadamard_column(g: &[f64], k: &[f64], w: &mut [f64], r: &mut [f64]) -> f64 {
        let n = w.len();
        let (g, k, r) = (&g[..n], &k[..n], &mut r[..n]);
        for i in 0..n {
            let x = g[i] * k[i];
            w[i] = x;
            r[i] += x;
        }
        sum8(w)
    }
}
