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
use super::{Kernel, KernelSpec};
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

impl Kernel for Periodic {
    fn input_dim(&self) -> Option<usize> {
        Some(self.theta_ls.len())
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Mat<f64> {
        let ls = self.lengthscales();
        let (v, p) = (self.variance(), self.period());
        crate::linalg::clear_simd_upper();
        Mat::from_fn(x1.nrows(), x2.nrows(), |i, j| {
            let mut s = 0.0;
            for (d, l) in ls.iter().enumerate() {
                let sn = (PI * (x1[(i, d)] - x2[(j, d)]) / p).sin() / l;
                s += sn * sn;
            }
            v * (-0.5 * s).exp()
        })
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        vec![self.variance(); x.nrows()]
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
    fn set_params(&mut self, p: &[f64]) {
        let d = self.theta_ls.len();
        self.theta_ls.copy_from_slice(&p[..d]);
        if let Some(v) = self.theta_var.as_mut() {
            *v = p[d];
        }
        self.theta_period = p[self.idx_period()];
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
    ) {
        let ls = self.lengthscales();
        let dim = ls.len();
        let (v, p) = (self.variance(), self.period());
        let mut gls = vec![0.0; dim];
        let (mut gvar, mut gp) = (0.0, 0.0);
        crate::linalg::clear_simd_upper();
        let mut sin2 = vec![0.0; dim];
        let mut sin_2u = vec![0.0; dim];
        let mut u = vec![0.0; dim];
        for j in 0..x2.nrows() {
            for i in 0..x1.nrows() {
                let mut s = 0.0;
                for d in 0..dim {
                    let ud = PI * (x1[(i, d)] - x2[(j, d)]) / p;
                    let sn = ud.sin();
                    u[d] = ud;
                    sin2[d] = sn * sn;
                    sin_2u[d] = (2.0 * ud).sin();
                    s += sin2[d] / (ls[d] * ls[d]);
                }
                let e = (-0.5 * s).exp();
                let g = dk[(i, j)];
                gvar += g * e;
                // w = dL/ds = g · σ² · (−e/2)
                let w = -0.5 * g * v * e;
                for d in 0..dim {
                    let l2 = ls[d] * ls[d];
                    gls[d] += w * (-2.0 * sin2[d] / (l2 * ls[d]));
                    gp += w * (-sin_2u[d] * u[d] / (p * l2));
                    let dsdx = sin_2u[d] * PI / (p * l2);
                    if let Some(m) = dx1.as_mut() {
                        m[(i, d)] += w * dsdx;
                    }
                    if let Some(m) = dx2.as_mut() {
                        m[(j, d)] -= w * dsdx;
                    }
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
    }
    fn backward_diag(
        &self,
        _x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        _dx: Option<MatMut<'_, f64>>,
    ) {
        if let Some(tv) = self.theta_var {
            grad[self.theta_ls.len()] += dkdiag.iter().sum::<f64>() * T.derivative(tv);
        }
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
