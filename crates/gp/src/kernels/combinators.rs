//! Kernel combinators, as in GPflow (`gpflow.kernels.Sum`, `Product`) and GPyTorch
//! (`ScaleKernel`): [`Scale`] `σ² k`, [`Sum`] `Σ k_i`, [`Product`] `Π k_i`.
//!
//! Parameter order: `Scale` has `variance` then the inner kernel's (names prefixed `inner.`);
//! `Sum` / `Product` concatenate their children's in order (names prefixed `k{i}.`).

use faer::{Mat, MatMut, MatRef};

use super::stationary::check_positive;
use super::{
    check_backward, check_backward_diag, check_input, check_inputs, check_params, check_same_shape,
    Kernel, KernelSpec,
};
use crate::error::Result;
use crate::optim::Transform;

const T: Transform = Transform::Softplus;

/// `σ² k(x, x')` with a learned (softplus) variance σ² — GPyTorch's `ScaleKernel`,
/// scikit-learn's `ConstantKernel() * k`.
#[derive(Debug)]
pub struct Scale {
    theta_var: f64,
    inner: Box<dyn Kernel>,
}

impl Clone for Scale {
    fn clone(&self) -> Self {
        Self {
            theta_var: self.theta_var,
            inner: self.inner.boxed_clone(),
        }
    }
}

impl Scale {
    /// Wraps `inner` with variance `variance > 0`.
    pub fn new(variance: f64, inner: Box<dyn Kernel>) -> Result<Self> {
        check_positive("scale variance", variance)?;
        Ok(Self {
            theta_var: T.inverse(variance),
            inner,
        })
    }

    /// The constrained variance σ².
    pub fn variance(&self) -> f64 {
        T.forward(self.theta_var)
    }

    /// The wrapped kernel.
    pub fn inner(&self) -> &dyn Kernel {
        self.inner.as_ref()
    }
}

impl Kernel for Scale {
    fn input_dim(&self) -> Option<usize> {
        self.inner.input_dim()
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let v = self.variance();
        let mut k = self.inner.k(x1, x2)?;
        for j in 0..k.ncols() {
            for e in k.col_as_slice_mut(j) {
                *e *= v;
            }
        }
        Ok(k)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        let v = self.variance();
        Ok(self.inner.k_diag(x)?.into_iter().map(|e| e * v).collect())
    }
    fn n_params(&self) -> usize {
        1 + self.inner.n_params()
    }
    fn params(&self) -> Vec<f64> {
        let mut p = vec![self.theta_var];
        p.extend(self.inner.params());
        p
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("Scale::set_params", self.n_params(), p)?;
        self.inner.set_params(&p[1..])?;
        self.theta_var = p[0];
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        let mut n = vec!["variance".to_string()];
        n.extend(
            self.inner
                .param_names()
                .into_iter()
                .map(|s| format!("inner.{s}")),
        );
        n
    }
    fn natural_params(&self) -> Vec<f64> {
        let mut p = vec![self.variance()];
        p.extend(self.inner.natural_params());
        p
    }
    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Scale::backward",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let v = self.variance();
        let ki = self.inner.k(x1, x2)?;
        let mut gv = 0.0;
        let mut scaled = Mat::<f64>::zeros(dk.nrows(), dk.ncols());
        for j in 0..dk.ncols() {
            let (dc, kc) = (dk.col(j), ki.col_as_slice(j));
            for (i, s) in scaled.col_as_slice_mut(j).iter_mut().enumerate() {
                let g = dc[i];
                gv += g * kc[i];
                *s = v * g;
            }
        }
        grad[0] += gv * T.derivative(self.theta_var);
        self.inner
            .backward(x1, x2, scaled.as_ref(), &mut grad[1..], dx1, dx2)
    }
    fn backward_with_k(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        k: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Scale::backward_with_k",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        check_same_shape("Scale::backward_with_k", "k", k, dk)?;
        // K = σ² K_inner: recover K_inner instead of recomputing it
        let v = self.variance();
        let inv = 1.0 / v;
        let (n, m) = (dk.nrows(), dk.ncols());
        let mut ki = Mat::<f64>::zeros(n, m);
        let mut scaled = Mat::<f64>::zeros(n, m);
        let mut gv = 0.0;
        for j in 0..m {
            let (dc, kc) = (dk.col(j), k.col(j));
            let kic = ki.col_as_slice_mut(j);
            for i in 0..n {
                kic[i] = kc[i] * inv;
                gv += dc[i] * kic[i];
            }
            for (i, sv) in scaled.col_as_slice_mut(j).iter_mut().enumerate() {
                *sv = v * dc[i];
            }
        }
        grad[0] += gv * T.derivative(self.theta_var);
        self.inner.backward_with_k(
            x1,
            x2,
            ki.as_ref(),
            scaled.as_ref(),
            &mut grad[1..],
            dx1,
            dx2,
        )
    }
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Scale::backward_diag",
            self.input_dim(),
            self.n_params(),
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        let v = self.variance();
        let kd = self.inner.k_diag(x)?;
        let gv: f64 = kd.iter().zip(dkdiag).map(|(a, b)| a * b).sum();
        grad[0] += gv * T.derivative(self.theta_var);
        let scaled: Vec<f64> = dkdiag.iter().map(|g| g * v).collect();
        self.inner.backward_diag(x, &scaled, &mut grad[1..], dx)
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Scale {
            variance: self.variance(),
            inner: Box::new(self.inner.spec()),
        }
    }
    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

fn offsets(children: &[Box<dyn Kernel>]) -> Vec<usize> {
    let mut o = vec![0];
    for c in children {
        o.push(o.last().copied().unwrap_or(0) + c.n_params());
    }
    o
}

fn clone_children(c: &[Box<dyn Kernel>]) -> Vec<Box<dyn Kernel>> {
    c.iter().map(|k| k.boxed_clone()).collect()
}

macro_rules! params_impl {
    () => {
        fn input_dim(&self) -> Option<usize> {
            self.children.iter().find_map(|c| c.input_dim())
        }
        fn n_params(&self) -> usize {
            self.children.iter().map(|c| c.n_params()).sum()
        }
        fn params(&self) -> Vec<f64> {
            self.children.iter().flat_map(|c| c.params()).collect()
        }
        fn set_params(&mut self, p: &[f64]) -> Result<()> {
            check_params("Sum / Product::set_params", self.n_params(), p)?;
            let o = offsets(&self.children);
            for (i, c) in self.children.iter_mut().enumerate() {
                c.set_params(&p[o[i]..o[i + 1]])?;
            }
            Ok(())
        }
        fn param_names(&self) -> Vec<String> {
            self.children
                .iter()
                .enumerate()
                .flat_map(|(i, c)| {
                    c.param_names()
                        .into_iter()
                        .map(move |s| format!("k{i}.{s}"))
                })
                .collect()
        }
        fn natural_params(&self) -> Vec<f64> {
            self.children
                .iter()
                .flat_map(|c| c.natural_params())
                .collect()
        }
        fn boxed_clone(&self) -> Box<dyn Kernel> {
            Box::new(Self {
                children: clone_children(&self.children),
            })
        }
    };
}

/// `Σ_i k_i(x, x')` (GPflow `Sum`).
#[derive(Debug)]
pub struct Sum {
    children: Vec<Box<dyn Kernel>>,
}

/// `Π_i k_i(x, x')` (GPflow `Product`).
#[derive(Debug)]
pub struct Product {
    children: Vec<Box<dyn Kernel>>,
}

impl Sum {
    /// Sum of at least one kernel (input dimensions are checked by [`KernelSpec::build`]).
    pub fn new(children: Vec<Box<dyn Kernel>>) -> Self {
        Self { children }
    }
    /// The summands.
    pub fn children(&self) -> &[Box<dyn Kernel>] {
        &self.children
    }
}

impl Product {
    /// Product of at least one kernel.
    pub fn new(children: Vec<Box<dyn Kernel>>) -> Self {
        Self { children }
    }
    /// The factors.
    pub fn children(&self) -> &[Box<dyn Kernel>] {
        &self.children
    }
}

impl Kernel for Sum {
    params_impl!();
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Sum::k", self.input_dim(), x1, x2)?;
        let mut k = Mat::<f64>::zeros(x1.nrows(), x2.nrows());
        for c in &self.children {
            k += c.k(x1, x2)?;
        }
        Ok(k)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        check_input("Sum::k_diag", self.input_dim(), x)?;
        let mut d = vec![0.0; x.nrows()];
        for c in &self.children {
            for (a, b) in d.iter_mut().zip(c.k_diag(x)?) {
                *a += b;
            }
        }
        Ok(d)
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
            "Sum::backward",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let o = offsets(&self.children);
        for (i, c) in self.children.iter().enumerate() {
            c.backward(
                x1,
                x2,
                dk,
                &mut grad[o[i]..o[i + 1]],
                dx1.as_mut().map(|m| m.as_mut()),
                dx2.as_mut().map(|m| m.as_mut()),
            )?;
        }
        Ok(())
    }
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        mut dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Sum::backward_diag",
            self.input_dim(),
            self.n_params(),
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        let o = offsets(&self.children);
        for (i, c) in self.children.iter().enumerate() {
            c.backward_diag(
                x,
                dkdiag,
                &mut grad[o[i]..o[i + 1]],
                dx.as_mut().map(|m| m.as_mut()),
            )?;
        }
        Ok(())
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Sum {
            kernels: self.children.iter().map(|c| c.spec()).collect(),
        }
    }
}

impl Kernel for Product {
    params_impl!();
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Product::k", self.input_dim(), x1, x2)?;
        let mut k = Mat::<f64>::from_fn(x1.nrows(), x2.nrows(), |_, _| 1.0);
        for c in &self.children {
            let kc = c.k(x1, x2)?;
            for j in 0..k.ncols() {
                for (a, b) in k.col_as_slice_mut(j).iter_mut().zip(kc.col_as_slice(j)) {
                    *a *= b;
                }
            }
        }
        Ok(k)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        check_input("Product::k_diag", self.input_dim(), x)?;
        let mut d = vec![1.0; x.nrows()];
        for c in &self.children {
            for (a, b) in d.iter_mut().zip(c.k_diag(x)?) {
                *a *= b;
            }
        }
        Ok(d)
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
            "Product::backward",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let o = offsets(&self.children);
        let ks = self
            .children
            .iter()
            .map(|c| c.k(x1, x2))
            .collect::<Result<Vec<Mat<f64>>>>()?;
        for (i, c) in self.children.iter().enumerate() {
            // dL/dK_i = dL/dK ∘ Π_{j≠i} K_j (no division, so zeros in other factors are safe)
            let mut g = dk.to_owned();
            for (j, kj) in ks.iter().enumerate() {
                if j != i {
                    for col in 0..g.ncols() {
                        for (a, b) in g.col_as_slice_mut(col).iter_mut().zip(kj.col_as_slice(col)) {
                            *a *= b;
                        }
                    }
                }
            }
            c.backward(
                x1,
                x2,
                g.as_ref(),
                &mut grad[o[i]..o[i + 1]],
                dx1.as_mut().map(|m| m.as_mut()),
                dx2.as_mut().map(|m| m.as_mut()),
            )?;
        }
        Ok(())
    }
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        mut dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Product::backward_diag",
            self.input_dim(),
            self.n_params(),
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        let o = offsets(&self.children);
        let ks = self
            .children
            .iter()
            .map(|c| c.k_diag(x))
            .collect::<Result<Vec<Vec<f64>>>>()?;
        for (i, c) in self.children.iter().enumerate() {
            let mut g = dkdiag.to_vec();
            for (j, kj) in ks.iter().enumerate() {
                if j != i {
                    for (a, b) in g.iter_mut().zip(kj) {
                        *a *= b;
                    }
                }
            }
            c.backward_diag(
                x,
                &g,
                &mut grad[o[i]..o[i + 1]],
                dx.as_mut().map(|m| m.as_mut()),
            )?;
        }
        Ok(())
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Product {
            kernels: self.children.iter().map(|c| c.spec()).collect(),
        }
    }
}
