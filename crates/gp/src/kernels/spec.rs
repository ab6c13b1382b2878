//! Building kernels from their serde form: [`KernelSpec::build`], [`KernelSpec::build_for_dim`],
//! the CLI expression parser [`KernelSpec::parse`] and the default [`KernelSpec::scaled_se`].
//!
//! Kept apart from `mod.rs` (the [`Kernel`] trait and the [`KernelSpec`] tree) so that the
//! kernel files import the trait and this file imports the kernels, with no circle between them.

use super::{
    Constant, Kernel, KernelSpec, Linear, Matern12, Matern32, Matern52, Periodic, Product, Scale,
    SquaredExponential, Sum,
};
use crate::error::{GpError, Result};

impl KernelSpec {
    /// Parses a kernel description for the CLI's `--kernel`: either a JSON [`KernelSpec`]
    /// (starts with `{`) or an expression of sums and products of names, e.g. `se`,
    /// `matern52+linear`, `se*periodic+constant`. Names (case-insensitive): `se` / `rbf`,
    /// `matern12` / `exponential`, `matern32`, `matern52`, `periodic` (period 1), `linear`,
    /// `constant`. Stationary and periodic parts get ARD lengthscales 1 over `input_dim`
    /// inputs; every product term containing one is wrapped in a [`Scale`] with variance 1.
    /// `se` alone is the default [`KernelSpec::scaled_se`].
    pub fn parse(s: &str, input_dim: usize) -> Result<Self> {
        let t = s.trim();
        if t.starts_with('{') {
            let spec: KernelSpec = serde_json::from_str(t).map_err(|e| GpError::InvalidConfig {
                what: format!("kernel JSON: {e}"),
            })?;
            spec.build_for_dim(input_dim)?;
            return Ok(spec);
        }
        if input_dim == 0 {
            return Err(GpError::InvalidConfig {
                what: "kernel needs at least one input dimension".into(),
            });
        }
        let ls = vec![1.0; input_dim];
        let mut terms = Vec::new();
        for term in t.split('+') {
            let mut factors = Vec::new();
            let mut needs_scale = false;
            for name in term.split('*') {
                let name = name.trim().to_ascii_lowercase();
                let (atom, scaled) = match name.as_str() {
                    "se" | "rbf" | "squared_exponential" | "squaredexponential" => {
                        (KernelSpec::SquaredExponential { lengthscales: ls.clone(), variance: None }, true)
                    }
                    "matern12" | "exponential" => (KernelSpec::Matern12 { lengthscales: ls.clone(), variance: None }, true),
                    "matern32" => (KernelSpec::Matern32 { lengthscales: ls.clone(), variance: None }, true),
                    "matern52" => (KernelSpec::Matern52 { lengthscales: ls.clone(), variance: None }, true),
                    "periodic" => (KernelSpec::Periodic { lengthscales: ls.clone(), period: 1.0, variance: None }, true),
                    "linear" => (KernelSpec::Linear { variance: 1.0 }, false),
                    "constant" => (KernelSpec::Constant { variance: 1.0 }, false),
                    other => {
                        return Err(GpError::InvalidConfig {
                            what: format!(
                                "unknown kernel {other:?} in {s:?} (expected se, matern12, matern32, matern52, periodic, linear, constant, sums with + and products with *, or JSON)"
                            ),
                        })
                    }
                };
                needs_scale |= scaled;
                factors.push(atom);
            }
            let prod = if factors.len() == 1 {
                factors.remove(0)
            } else {
                KernelSpec::Product { kernels: factors }
            };
            terms.push(if needs_scale {
                KernelSpec::Scale {
                    variance: 1.0,
                    inner: Box::new(prod),
                }
            } else {
                prod
            });
        }
        Ok(if terms.len() == 1 {
            terms.remove(0)
        } else {
            KernelSpec::Sum { kernels: terms }
        })
    }

    /// The default kernel of the CLI and the thesis: `Scale(SquaredExponential)` with ARD
    /// lengthscales, all hyperparameters 1 (GPyTorch `ScaleKernel(RBFKernel(ard_num_dims=d))`).
    pub fn scaled_se(input_dim: usize, lengthscale: f64, variance: f64) -> Self {
        KernelSpec::Scale {
            variance,
            inner: Box::new(KernelSpec::SquaredExponential {
                lengthscales: vec![lengthscale; input_dim],
                variance: None,
            }),
        }
    }

    /// Builds the kernel, validating values (positive, finite) and that all parts of a
    /// combinator agree on the input dimension.
    pub fn build(&self) -> Result<Box<dyn Kernel>> {
        Ok(match self {
            KernelSpec::SquaredExponential {
                lengthscales,
                variance,
            } => Box::new(SquaredExponential::new(lengthscales, *variance)?),
            KernelSpec::Matern12 {
                lengthscales,
                variance,
            } => Box::new(Matern12::new(lengthscales, *variance)?),
            KernelSpec::Matern32 {
                lengthscales,
                variance,
            } => Box::new(Matern32::new(lengthscales, *variance)?),
            KernelSpec::Matern52 {
                lengthscales,
                variance,
            } => Box::new(Matern52::new(lengthscales, *variance)?),
            KernelSpec::Linear { variance } => Box::new(Linear::new(*variance)?),
            KernelSpec::Periodic {
                lengthscales,
                period,
                variance,
            } => Box::new(Periodic::new(lengthscales, *period, *variance)?),
            KernelSpec::Constant { variance } => Box::new(Constant::new(*variance)?),
            KernelSpec::Scale { variance, inner } => {
                Box::new(Scale::new(*variance, inner.build()?)?)
            }
            KernelSpec::Sum { kernels } => Box::new(Sum::new(build_children("Sum", kernels)?)),
            KernelSpec::Product { kernels } => {
                Box::new(Product::new(build_children("Product", kernels)?))
            }
        })
    }

    /// Builds the kernel and checks it accepts inputs of dimension `d`.
    pub fn build_for_dim(&self, d: usize) -> Result<Box<dyn Kernel>> {
        let k = self.build()?;
        if let Some(kd) = k.input_dim() {
            if kd != d {
                return Err(GpError::ShapeMismatch {
                    op: "kernel input dimension",
                    expected: format!("D = {kd}"),
                    got: format!("D = {d}"),
                });
            }
        }
        Ok(k)
    }
}

fn build_children(op: &'static str, specs: &[KernelSpec]) -> Result<Vec<Box<dyn Kernel>>> {
    if specs.is_empty() {
        return Err(GpError::InvalidConfig {
            what: format!("{op} kernel needs at least one child"),
        });
    }
    let children = specs
        .iter()
        .map(|s| s.build())
        .collect::<Result<Vec<_>>>()?;
    let mut dim: Option<usize> = None;
    for c in &children {
        if let Some(d) = c.input_dim() {
            match dim {
                Some(d0) if d0 != d => {
                    return Err(GpError::ShapeMismatch {
                        op,
                        expected: format!("D = {d0}"),
                        got: format!("D = {d}"),
                    })
                }
                _ => dim = Some(d),
            }
        }
    }
    Ok(children)
}
