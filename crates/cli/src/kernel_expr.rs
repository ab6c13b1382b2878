//! `--kernel` expressions: sums of products of named kernels, each scaled, e.g. `se`,
//! `matern52`, `se+linear`, `se*periodic`, or a JSON `KernelSpec` for full control.
//!
//! Atoms: `se` (alias `rbf`), `matern12`, `matern32`, `matern52`, `linear`, `periodic`,
//! `constant`. Each stationary atom gets ARD lengthscales (one per input column, starting at 1)
//! and each product term is wrapped in a learned `Scale`, as GPyTorch's
//! `ScaleKernel(RBFKernel(ard_num_dims=D))` does.

use anyhow::{bail, Context, Result};
use gprl_gp::kernels::KernelSpec;

/// Parse a kernel expression (or a JSON spec when it starts with `{`) for inputs of dimension `d`.
pub fn parse(expr: &str, d: usize) -> Result<KernelSpec> {
    let expr = expr.trim();
    if expr.starts_with('{') {
        let spec: KernelSpec =
            serde_json::from_str(expr).context("--kernel: malformed JSON kernel spec")?;
        spec.build_for_dim(d).context("--kernel")?;
        return Ok(spec);
    }
    if expr.is_empty() {
        bail!("--kernel: empty expression");
    }
    let mut terms = Vec::new();
    for term in expr.split('+') {
        let mut factors = Vec::new();
        for atom in term.split('*') {
            factors.push(atom_spec(atom.trim(), d)?);
        }
        let inner = if factors.len() == 1 {
            factors.remove(0)
        } else {
            KernelSpec::Product { kernels: factors }
        };
        terms.push(match inner {
            // A constant already has its own variance.
            KernelSpec::Constant { .. } => inner,
            _ => KernelSpec::Scale {
                variance: 1.0,
                inner: Box::new(inner),
            },
        });
    }
    let spec = if terms.len() == 1 {
        terms.remove(0)
    } else {
        KernelSpec::Sum { kernels: terms }
    };
    spec.build_for_dim(d).context("--kernel")?;
    Ok(spec)
}

fn atom_spec(atom: &str, d: usize) -> Result<KernelSpec> {
    let ls = vec![1.0; d];
    Ok(match atom.to_ascii_lowercase().as_str() {
        "se" | "rbf" => KernelSpec::SquaredExponential { lengthscales: ls, variance: None },
        "matern12" => KernelSpec::Matern12 { lengthscales: ls, variance: None },
        "matern32" => KernelSpec::Matern32 { lengthscales: ls, variance: None },
        "matern52" => KernelSpec::Matern52 { lengthscales: ls, variance: None },
        "periodic" => KernelSpec::Periodic { lengthscales: ls, period: 1.0, variance: None },
        "linear" => KernelSpec::Linear { variance: 1.0 },
        "constant" => KernelSpec::Constant { variance: 1.0 },
        "" => bail!("--kernel: empty term in the expression"),
        other => bail!(
            "--kernel: unknown kernel '{other}' (known: se, rbf, matern12, matern32, matern52, periodic, linear, constant; combine with + and *)"
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_sums_and_products() {
        assert!(matches!(parse("se", 3).unwrap(), KernelSpec::Scale { .. }));
        match parse("se*periodic + linear", 2).unwrap() {
            KernelSpec::Sum { kernels } => {
                assert_eq!(kernels.len(), 2);
                assert!(
                    matches!(&kernels[0], KernelSpec::Scale { inner, .. } if matches!(**inner, KernelSpec::Product { .. }))
                );
            }
            other => panic!("expected a sum, got {other:?}"),
        }
        let k = parse("matern52", 4).unwrap().build_for_dim(4).unwrap();
        assert_eq!(k.n_params(), 5);
    }

    #[test]
    fn rejects_bad_expressions() {
        for bad in ["", "se+", "gaussian", "se**linear", "{not json"] {
            assert!(parse(bad, 2).is_err(), "{bad:?} should fail");
        }
    }
}
