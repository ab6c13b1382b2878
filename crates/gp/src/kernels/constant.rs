//! Constant kernel `k(x, x') = σ²` (GPflow `Constant`, scikit-learn `ConstantKernel`).
//! One parameter, `variance` (softplus). Accepts any input dimension.

use faer::{Mat, MatMut, MatRef};

use super::stationary::check_positive;
use super::{Kernel, KernelSpec};
use crate::error::Result;
use crate::optim::Transform;

const T: Transform = Transform::Softplus;

/// `σ²` for every pair of inputs.
#[derive(Debug, Clone)]
pub struct Constant {
    theta_var: f64,
}

impl Constant {
    /// New constant kernel with variance `variance > 0`.
    pub fn new(variance: f64) -> Result<Self> {
        check_positive("constant variance", variance)?;
        Ok(Self {
            theta_var: T.inverse(variance),
        })
    }
    /// σ².
    pub fn variance(&self) -> f64 {
        T.forward(self.theta_var)
    }
}

impl Kernel for Constant {
    fn input_dim(&self) -> Option<usize> {
        None
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Mat<f64> {
        let v = self.variance();
        Mat::from_fn(x1.nrows(), x2.nrows(), |_, _| v)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        vec![self.variance(); x.nrows()]
    }
    fn n_params(&self) -> usize {
        1
    }
    fn params(&self) -> Vec<f64> {
        vec![self.theta_var]
    }
    fn set_params(&mut self, p: &[f64]) {
        self.theta_var = p[0];
    }
    fn param_names(&self) -> Vec<String> {
        vec!["variance".into()]
    }
    fn natural_params(&self) -> Vec<f64> {
        vec![self.variance()]
    }
    fn backward(
        &self,
        _x1: MatRef<'_, f64>,
        _x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        _dx1: Option<MatMut<'_, f64>>,
        _dx2: Option<MatMut<'_, f64>>,
    ) {
        let mut s = 0.0;
        for j in 0..dk.ncols() {
            for i in 0..dk.nrows() {
                s += dk[(i, j)];
            }
        }
        grad[0] += s * T.derivative(self.theta_var);
    }
    fn backward_diag(
        &self,
        _x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        _dx: Option<MatMut<'_, f64>>,
    ) {
        grad[0] += dkdiag.iter().sum::<f64>() * T.derivative(self.theta_var);
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Constant {
            variance: self.variance(),
        }
    }
    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}
