//! Periodic kernel, GPflow convention (`gpflow.kernels.Periodic(SquaredExponential)`):
//!
//! `k(x, x') = σ² exp(−½ Σ_d sin²(π (x_d − x'_d) / p) / ℓ_d²)`
//!
//! with one period `p` shared by all dimensions and ARD lengthscales. (GPyTorch's
//! `PeriodicKernel` and scikit-learn's `ExpSineSquared` use `exp(−2 sin²(·)/ℓ²)`: their ℓ is
//! half of ours.) Parameters (softplus): `lengthscale[0..D]`, `variance` if present, `period`.

use std::f64::consts::PI;

use faer::{Mat, MatMut, MatRef};

use super::stationary::check_positive;
use super::{
    check_backward, check_backward_diag, check_input, check_inputs, check_params, Kernel,
    KernelSpec,
};
use crate::error::Result;
use crate::optim::Transform;

const T: Transform = Transform::Softplus;

/// GPflow-style periodic kernel; see the module docs.
#[derive(Debug, Clone)]
pub struct Periodic {
    theta_ls: Vec<f64>,
    theta_var: Option<f64>,
    theta_period: f64,
}

impl Periodic {
    /// New periodic kernel (all values positive).
    pub fn new(lengthscales: &[f64], period: f64, variance: Option<f64>) -> Result<Self> {
        if lengthscales.is_empty() {
            return Err(crate::error::GpError::InvalidConfig {
                what: "periodic kernel needs at least one lengthscale".into(),
            });
        }
        for &l in lengthscales {
            check_positive("lengthscale", l)?;
        }
        check_positive("period", period)?;
        if let Some(v) = variance {
            check_positive("kernel variance", v)?;
        }
        Ok(Self {
            theta_ls: lengthscales.iter().map(|&l| T.inverse(l)).collect(),
            theta_var: variance.map(|v| T.inverse(v)),
            theta_period: T.inverse(period),
        })
    }
    /// Constrained lengthscales.
    pub fn lengthscales(&self) -> Vec<f64> {
        self.theta_ls.iter().map(|&t| T.forward(t)).collect()
    }
    /// σ² (1 without a variance parameter).
    pub fn variance(&self) -> f64 {
        self.theta_var.map_or(1.0, |t| T.forward(t))
    }
    /// The period p.
    pub fn period(&self) -> f64 {
        T.forward(self.theta_period)
    }
    fn idx_period(&self) -> usize {
        self.theta_ls.len() + usize::from(self.theta_var.is_some())
    }
}

/// `(sin(π x / p), cos(π x / p))` element-wise, `[N, D]` each.
fn sincos(x: MatRef<'_, f64>, p: f64) -> (Mat<f64>, Mat<f64>) {
    let mut s = Mat::<f64>::zeros(x.nrows(), x.ncols());
    let mut c = Mat::<f64>::zeros(x.nrows(), x.ncols());
    for d in 0..x.ncols() {
        let xc = x.col(d);
        for i in 0..x.nrows() {
            let (si, ci) = (PI * xc[i] / p).sin_cos();
            s[(i, d)] = si;
            c[(i, d)] = ci;
        }
    }
    (s, c)
}

impl Kernel for Periodic {
    fn input_dim(&self) -> Option<usize> {
        Some(self.theta_ls.len())
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Periodic::k", self.input_dim(), x1, x2)?;
        let ls = self.lengthscales();
        let (v, p) = (self.variance(), self.period());
        let (s1, c1) = sincos(x1, p);
        let (s2, c2) = sincos(x2, p);
        let (n, m) = (x1.nrows(), x2.nrows());
        let mut k = Mat::<f64>::zeros(n, m);
        for j in 0..m {
            let kc = k.col_as_slice_mut(j);
            for (d, l) in ls.iter().enumerate() {
                let (sj, cj, il2) = (s2[(j, d)], c2[(j, d)], 1.0 / (l * l));
                let (s1d, c1d) = (s1.col_as_slice(d), c1.col_as_slice(d));
                for i in 0..n {
                    // sin(π(x1 − x2)/p) = sin a cos b − cos a sin b
                    let sn = s1d[i] * cj - c1d[i] * sj;
                    kc[i] += sn * sn * il2;
                }
            }
            for e in kc.iter_mut() {
                *e = v * (-0.5 * *e).exp();
            }
        }
        Ok(k)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        check_input("Periodic::k_diag", self.input_dim(), x)?;
        Ok(vec![self.variance(); x.nrows()])
    }
    fn n_params(&self) -> usize {
        self.idx_period() + 1
    }
    fn params(&self) -> Vec<f64> {
        let mut p = self.theta_ls.clone();
        p.extend(self.theta_var);
        p.push(self.theta_period);
        p
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("Periodic::set_params", self.n_params(), p)?;
        let d = self.theta_ls.len();
        self.theta_ls.copy_from_slice(&p[..d]);
        if let Some(v) = self.theta_var.as_mut() {
            *v = p[d];
        }
        self.theta_period = p[self.idx_period()];
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        let mut n: Vec<String> = (0..self.theta_ls.len())
            .map(|d| format!("lengthscale[{d}]"))
            .collect();
        if self.theta_var.is_some() {
            n.push("variance".into());
        }
        n.push("period".into());
        n
    }
    fn natural_params(&self) -> Vec<f64> {
        let mut n = self.lengthscales();
        if self.theta_var.is_some() {
            n.push(self.variance());
        }
        n.push(self.period());
        n
    }
    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        mut dx1: Option<MatMut<'_, f64>>,
        mut dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Periodic::backward",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let ls = self.lengthscales();
        let dim = ls.len();
        let (v, p) = (self.variance(), self.period());
        let mut gls = vec![0.0; dim];
        let (mut gvar, mut gp) = (0.0, 0.0);
        let (s1, c1) = sincos(x1, p);
        let (s2, c2) = sincos(x2, p);
        let (n, m) = (x1.nrows(), x2.nrows());
        let mut w = vec![0.0; n];
        for j in 0..m {
            // r²_i = Σ_d sin²(u_id)/ℓ_d², then w_i = dL/ds_i = g σ² (−e/2)
            w.fill(0.0);
            for (d, l) in ls.iter().enumerate() {
                let (sj, cj, il2) = (s2[(j, d)], c2[(j, d)], 1.0 / (l * l));
                let (s1d, c1d) = (s1.col_as_slice(d), c1.col_as_slice(d));
                for i in 0..n {
                    let sn = s1d[i] * cj - c1d[i] * sj;
                    w[i] += sn * sn * il2;
                }
            }
            let gc = dk.col(j);
            for (i, wi) in w.iter_mut().enumerate() {
                let e = (-0.5 * *wi).exp();
                gvar += gc[i] * e;
                *wi = -0.5 * gc[i] * v * e;
            }
            for (d, l) in ls.iter().enumerate() {
                let l2 = l * l;
                let (sj, cj) = (s2[(j, d)], c2[(j, d)]);
                let (s1d, c1d) = (s1.col_as_slice(d), c1.col_as_slice(d));
                let x1d = x1.col(d);
                let x2j = x2[(j, d)];
                let (mut acc_l, mut acc_p, mut acc_x2) = (0.0, 0.0, 0.0);
                for i in 0..n {
                    let sn = s1d[i] * cj - c1d[i] * sj;
                    let cs = c1d[i] * cj + s1d[i] * sj;
                    let sin_2u = 2.0 * sn * cs;
                    let u = PI * (x1d[i] - x2j) / p;
                    acc_l += w[i] * sn * sn;
                    acc_p += w[i] * sin_2u * u;
                    let t = w[i] * sin_2u;
                    acc_x2 += t;
                    if let Some(mx) = dx1.as_mut() {
                        mx[(i, d)] += t * PI / (p * l2);
                    }
                }
                // ds/dℓ = −2 sin²/ℓ³; ds/dp = −sin(2u) u/(p ℓ²); ds/dx = sin(2u) π/(p ℓ²)
                gls[d] += -2.0 * acc_l / (l2 * l);
                gp += -acc_p / (p * l2);
                if let Some(mx) = dx2.as_mut() {
                    mx[(j, d)] -= acc_x2 * PI / (p * l2);
                }
            }
        }
        for d in 0..dim {
            grad[d] += gls[d] * T.derivative(self.theta_ls[d]);
        }
        if let Some(tv) = self.theta_var {
            grad[dim] += gvar * T.derivative(tv);
        }
        grad[self.idx_period()] += gp * T.derivative(self.theta_period);
        Ok(())
    }
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Periodic::backward_diag",
            self.input_dim(),
            self.n_params(),
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        if let Some(tv) = self.theta_var {
            grad[self.theta_ls.len()] += dkdiag.iter().sum::<f64>() * T.derivative(tv);
        }
        Ok(())
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Periodic {
            lengthscales: self.lengthscales(),
            period: self.period(),
            variance: self.theta_var.map(|t| T.forward(t)),
        }
    }
    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}
