//! Kernel tests: central finite differences for the gradients wrt unconstrained parameters and
//! both inputs (for `k` and `k_diag`), positive semi-definiteness, and serde round trips.

use faer::Mat;
use gprl_gp::kernels::{Kernel, KernelSpec};
use gprl_gp::linalg::Cholesky;

fn inputs(n: usize, d: usize, seed: u64) -> Mat<f64> {
    // deterministic pseudo-random points in [-1.5, 1.5]
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    Mat::from_fn(n, d, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.5
    })
}

fn weights(n: usize, m: usize) -> Mat<f64> {
    Mat::from_fn(n, m, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin())
}

/// L(θ, x1, x2) = Σ W ∘ k(x1, x2) + Σ w ∘ k_diag(x1)
fn loss(k: &dyn Kernel, x1: &Mat<f64>, x2: &Mat<f64>, w: &Mat<f64>, wd: &[f64]) -> f64 {
    let kk = k.k(x1.as_ref(), x2.as_ref()).unwrap();
    let kd = k.k_diag(x1.as_ref()).unwrap();
    let mut s = 0.0;
    for j in 0..kk.ncols() {
        for i in 0..kk.nrows() {
            s += w[(i, j)] * kk[(i, j)];
        }
    }
    s + kd.iter().zip(wd).map(|(a, b)| a * b).sum::<f64>()
}

fn rel_err(fd: f64, an: f64) -> f64 {
    (fd - an).abs() / fd.abs().max(an.abs()).max(1e-2)
}

fn check_gradients(spec: &KernelSpec, d: usize) {
    let mut k = spec.build().unwrap();
    let (n, m) = (5, 4);
    let x1 = inputs(n, d, 1);
    let x2 = inputs(m, d, 2);
    let w = weights(n, m);
    let wd: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let p = k.params();
    let mut grad = vec![0.0; k.n_params()];
    let mut dx1 = Mat::<f64>::zeros(n, d);
    let mut dx2 = Mat::<f64>::zeros(m, d);
    k.backward(
        x1.as_ref(),
        x2.as_ref(),
        w.as_ref(),
        &mut grad,
        Some(dx1.as_mut()),
        Some(dx2.as_mut()),
    )
    .unwrap();
    k.backward_diag(x1.as_ref(), &wd, &mut grad, Some(dx1.as_mut()))
        .unwrap();
    let h = 1e-5;
    let names = k.param_names();
    for i in 0..p.len() {
        let mut pp = p.clone();
        pp[i] += h;
        k.set_params(&pp).unwrap();
        let fp = loss(k.as_ref(), &x1, &x2, &w, &wd);
        pp[i] -= 2.0 * h;
        k.set_params(&pp).unwrap();
        let fm = loss(k.as_ref(), &x1, &x2, &w, &wd);
        k.set_params(&p).unwrap();
        let fd = (fp - fm) / (2.0 * h);
        assert!(
            rel_err(fd, grad[i]) < 1e-5,
            "{spec:?} param {}: fd {fd} analytic {}",
            names[i],
            grad[i]
        );
    }
    for (which, x, g) in [(1, &x1, &dx1), (2, &x2, &dx2)] {
        for i in 0..x.nrows() {
            for c in 0..d {
                let mut xp = x.clone();
                xp[(i, c)] += h;
                let mut xm = x.clone();
                xm[(i, c)] -= h;
                let (fp, fm) = if which == 1 {
                    (
                        loss(k.as_ref(), &xp, &x2, &w, &wd),
                        loss(k.as_ref(), &xm, &x2, &w, &wd),
                    )
                } else {
                    (
                        loss(k.as_ref(), &x1, &xp, &w, &wd),
                        loss(k.as_ref(), &x1, &xm, &w, &wd),
                    )
                };
                let fd = (fp - fm) / (2.0 * h);
                assert!(
                    rel_err(fd, g[(i, c)]) < 1e-5,
                    "{spec:?} dx{which}[{i},{c}]: fd {fd} analytic {}",
                    g[(i, c)]
                );
            }
        }
    }
}

fn check_psd_and_diag(spec: &KernelSpec, d: usize) {
    let k = spec.build().unwrap();
    let x = inputs(12, d, 3);
    let kxx = k.k(x.as_ref(), x.as_ref()).unwrap();
    let diag = k.k_diag(x.as_ref()).unwrap();
    for i in 0..12 {
        assert!(
            (kxx[(i, i)] - diag[i]).abs() < 1e-12 * (1.0 + diag[i].abs()),
            "{spec:?} diag"
        );
        for j in 0..12 {
            assert!(
                (kxx[(i, j)] - kxx[(j, i)]).abs() < 1e-12,
                "{spec:?} symmetry"
            );
        }
    }
    // PSD: factorises with at most a tiny relative jitter
    let c = Cholesky::factor(kxx.as_ref()).unwrap();
    let mean_diag = diag.iter().sum::<f64>() / 12.0;
    assert!(
        c.jitter() <= 1e-6 * mean_diag,
        "{spec:?} jitter {}",
        c.jitter()
    );
}

fn check_serde(spec: &KernelSpec) {
    let k = spec.build().unwrap();
    let json = serde_json::to_string(&k.spec()).unwrap();
    let back: KernelSpec = serde_json::from_str(&json).unwrap();
    let k2 = back.build().unwrap();
    assert_eq!(k.param_names(), k2.param_names());
    for (a, b) in k.params().iter().zip(k2.params()) {
        assert!(
            (a - b).abs() < 1e-12 * (1.0 + a.abs()),
            "{spec:?} serde round trip"
        );
    }
}

fn specs(d: usize) -> Vec<KernelSpec> {
    let ls: Vec<f64> = (0..d).map(|i| 0.7 + 0.4 * i as f64).collect();
    let se = KernelSpec::SquaredExponential {
        lengthscales: ls.clone(),
        variance: Some(1.3),
    };
    let m12 = KernelSpec::Matern12 {
        lengthscales: ls.clone(),
        variance: Some(0.8),
    };
    let m32 = KernelSpec::Matern32 {
        lengthscales: ls.clone(),
        variance: None,
    };
    let m52 = KernelSpec::Matern52 {
        lengthscales: ls.clone(),
        variance: Some(1.7),
    };
    let lin = KernelSpec::Linear { variance: 0.6 };
    let per = KernelSpec::Periodic {
        lengthscales: ls.clone(),
        period: 1.9,
        variance: Some(1.1),
    };
    let con = KernelSpec::Constant { variance: 0.4 };
    vec![
        se.clone(),
        KernelSpec::SquaredExponential {
            lengthscales: ls.clone(),
            variance: None,
        },
        m12.clone(),
        m32.clone(),
        m52.clone(),
        lin.clone(),
        per.clone(),
        con.clone(),
        KernelSpec::scaled_se(d, 0.9, 2.5),
        KernelSpec::Scale {
            variance: 0.7,
            inner: Box::new(m52.clone()),
        },
        KernelSpec::Sum {
            kernels: vec![se.clone(), lin.clone(), con.clone()],
        },
        KernelSpec::Product {
            kernels: vec![m32.clone(), per.clone()],
        },
        KernelSpec::Product {
            kernels: vec![
                KernelSpec::Sum {
                    kernels: vec![m12, lin],
                },
                se,
                con,
            ],
        },
    ]
}

#[test]
fn gradients_match_central_differences() {
    for d in [1, 3] {
        for s in specs(d) {
            check_gradients(&s, d);
        }
    }
}

#[test]
fn kernels_are_psd_and_diag_consistent() {
    for s in specs(2) {
        check_psd_and_diag(&s, 2);
    }
}

#[test]
fn specs_round_trip_through_serde() {
    for s in specs(3) {
        check_serde(&s);
    }
    // the JSON form is stable and readable
    let json = serde_json::to_string(&KernelSpec::scaled_se(2, 1.0, 1.0)).unwrap();
    assert_eq!(
        json,
        r#"{"type":"Scale","variance":1.0,"inner":{"type":"SquaredExponential","lengthscales":[1.0,1.0]}}"#
    );
}

#[test]
fn known_values() {
    // SE: σ² exp(−½ Σ (Δ/ℓ)²); Matérn 3/2: (1+√3 r) e^{−√3 r}
    let x1 = Mat::from_fn(1, 2, |_, j| [0.0, 1.0][j]);
    let x2 = Mat::from_fn(1, 2, |_, j| [1.0, 3.0][j]);
    let se = KernelSpec::SquaredExponential {
        lengthscales: vec![1.0, 2.0],
        variance: Some(2.0),
    }
    .build()
    .unwrap();
    let v = se.k(x1.as_ref(), x2.as_ref()).unwrap()[(0, 0)];
    assert!((v - 2.0 * (-0.5f64 * 2.0).exp()).abs() < 1e-14);
    let m32 = KernelSpec::Matern32 {
        lengthscales: vec![1.0, 2.0],
        variance: None,
    }
    .build()
    .unwrap();
    let r = 2f64.sqrt();
    let v = m32.k(x1.as_ref(), x2.as_ref()).unwrap()[(0, 0)];
    assert!((v - (1.0 + 3f64.sqrt() * r) * (-(3f64.sqrt()) * r).exp()).abs() < 1e-14);
    let per = KernelSpec::Periodic {
        lengthscales: vec![1.0, 1.0],
        period: 2.0,
        variance: None,
    }
    .build()
    .unwrap();
    // Δ = (1, 2), p = 2: sin²(π/2) + sin²(π) = 1
    let v = per.k(x1.as_ref(), x2.as_ref()).unwrap()[(0, 0)];
    assert!((v - (-0.5f64).exp()).abs() < 1e-14);
}

#[test]
fn invalid_specs_are_errors() {
    assert!(KernelSpec::SquaredExponential {
        lengthscales: vec![-1.0],
        variance: None
    }
    .build()
    .is_err());
    assert!(KernelSpec::SquaredExponential {
        lengthscales: vec![],
        variance: None
    }
    .build()
    .is_err());
    assert!(KernelSpec::Sum { kernels: vec![] }.build().is_err());
    let mismatch = KernelSpec::Sum {
        kernels: vec![
            KernelSpec::scaled_se(2, 1.0, 1.0),
            KernelSpec::Matern12 {
                lengthscales: vec![1.0; 3],
                variance: None,
            },
        ],
    };
    assert!(mismatch.build().is_err());
    assert!(KernelSpec::scaled_se(2, 1.0, 1.0).build_for_dim(3).is_err());
    assert!(KernelSpec::Scale {
        variance: f64::NAN,
        inner: Box::new(KernelSpec::Constant { variance: 1.0 })
    }
    .build()
    .is_err());
}

#[test]
fn backward_with_k_equals_backward() {
    let d = 3;
    for spec in specs(d) {
        let k = spec.build().unwrap();
        let x1 = inputs(6, d, 4);
        let x2 = inputs(5, d, 5);
        let w = weights(6, 5);
        let kk = k.k(x1.as_ref(), x2.as_ref()).unwrap();
        let mut g1 = vec![0.0; k.n_params()];
        let mut g2 = vec![0.0; k.n_params()];
        let (mut a1, mut b1) = (Mat::<f64>::zeros(6, d), Mat::<f64>::zeros(5, d));
        let (mut a2, mut b2) = (Mat::<f64>::zeros(6, d), Mat::<f64>::zeros(5, d));
        k.backward(
            x1.as_ref(),
            x2.as_ref(),
            w.as_ref(),
            &mut g1,
            Some(a1.as_mut()),
            Some(b1.as_mut()),
        )
        .unwrap();
        k.backward_with_k(
            x1.as_ref(),
            x2.as_ref(),
            kk.as_ref(),
            w.as_ref(),
            &mut g2,
            Some(a2.as_mut()),
            Some(b2.as_mut()),
        )
        .unwrap();
        for (p, q) in g1.iter().zip(&g2) {
            assert!(
                (p - q).abs() < 1e-10 * (1.0 + p.abs()),
                "{spec:?}: {p} vs {q}"
            );
        }
        for i in 0..6 {
            for c in 0..d {
                assert!((a1[(i, c)] - a2[(i, c)]).abs() < 1e-10);
            }
        }
        for i in 0..5 {
            for c in 0..d {
                assert!((b1[(i, c)] - b2[(i, c)]).abs() < 1e-10);
            }
        }
    }
}

#[test]
fn parse_kernel_expressions() {
    assert_eq!(
        KernelSpec::parse("se", 3).unwrap(),
        KernelSpec::scaled_se(3, 1.0, 1.0)
    );
    assert_eq!(
        KernelSpec::parse(" RBF ", 2).unwrap(),
        KernelSpec::scaled_se(2, 1.0, 1.0)
    );
    let k = KernelSpec::parse("matern52 + linear", 2)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(
        k.param_names(),
        [
            "k0.variance",
            "k0.inner.lengthscale[0]",
            "k0.inner.lengthscale[1]",
            "k1.variance"
        ]
    );
    let k = KernelSpec::parse("se*periodic+constant", 1)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(k.n_params(), 1 + 1 + 2 + 1);
    let json = r#"{"type":"Matern32","lengthscales":[1.0,2.0],"variance":1.0}"#;
    assert_eq!(
        KernelSpec::parse(json, 2).unwrap(),
        KernelSpec::Matern32 {
            lengthscales: vec![1.0, 2.0],
            variance: Some(1.0)
        }
    );
    assert!(KernelSpec::parse(json, 3).is_err());
    assert!(KernelSpec::parse("sqexp", 2).is_err());
    assert!(KernelSpec::parse("se+", 2).is_err());
    assert!(KernelSpec::parse("{not json", 2).is_err());
}

/// Inputs of the wrong width, mismatched gradient buffers and parameter vectors of the wrong
/// length are `ShapeMismatch` errors from every kernel (the combinators included), not panics;
/// non-finite parameters are `NonFinite`, and the kernel is left unchanged.
#[test]
fn bad_shapes_are_typed_errors_not_panics() {
    use gprl_gp::GpError;
    let d = 2;
    for spec in specs(d) {
        let mut k = spec.build().unwrap();
        let x = inputs(4, d, 1);
        let wide = inputs(4, d + 1, 2);
        let narrow = inputs(4, 1, 3);
        let shape = |r: gprl_gp::Result<()>| matches!(r, Err(GpError::ShapeMismatch { .. }));
        // x1 and x2 of different widths: an error for every kernel
        assert!(
            shape(k.k(x.as_ref(), wide.as_ref()).map(|_| ())),
            "{spec:?}"
        );
        if k.input_dim().is_some() {
            for bad in [&wide, &narrow] {
                assert!(
                    shape(k.k(bad.as_ref(), bad.as_ref()).map(|_| ())),
                    "{spec:?}"
                );
                assert!(shape(k.k_diag(bad.as_ref()).map(|_| ())), "{spec:?}");
                let mut g = vec![0.0; k.n_params()];
                let dk = weights(4, 4);
                assert!(shape(k.backward(
                    bad.as_ref(),
                    bad.as_ref(),
                    dk.as_ref(),
                    &mut g,
                    None,
                    None
                )));
                assert!(shape(k.backward_diag(
                    bad.as_ref(),
                    &[1.0; 4],
                    &mut g,
                    None
                )));
            }
        }
        let mut g = vec![0.0; k.n_params()];
        let dk_bad = weights(3, 4);
        assert!(shape(k.backward(
            x.as_ref(),
            x.as_ref(),
            dk_bad.as_ref(),
            &mut g,
            None,
            None
        )));
        let dk = weights(4, 4);
        let kk = k.k(x.as_ref(), x.as_ref()).unwrap();
        assert!(shape(k.backward_with_k(
            x.as_ref(),
            x.as_ref(),
            kk.subrows(0, 3),
            dk.as_ref(),
            &mut g,
            None,
            None
        )));
        let mut short = vec![0.0; k.n_params().saturating_sub(1)];
        if k.n_params() > 0 {
            assert!(shape(k.backward(
                x.as_ref(),
                x.as_ref(),
                dk.as_ref(),
                &mut short,
                None,
                None
            )));
            assert!(shape(k.backward_diag(
                x.as_ref(),
                &[1.0; 4],
                &mut short,
                None
            )));
        }
        let mut dx_bad = Mat::<f64>::zeros(3, d);
        assert!(shape(k.backward(
            x.as_ref(),
            x.as_ref(),
            dk.as_ref(),
            &mut g,
            Some(dx_bad.as_mut()),
            None
        )));
        assert!(shape(k.backward_diag(x.as_ref(), &[1.0; 3], &mut g, None)));
        let p = k.params();
        assert!(shape(k.set_params(&vec![0.5; p.len() + 1])));
        let mut nan = p.clone();
        if let Some(v) = nan.first_mut() {
            *v = f64::NAN;
            assert!(matches!(k.set_params(&nan), Err(GpError::NonFinite { .. })));
        }
        assert_eq!(k.params(), p, "{spec:?} changed by a refused set_params");
    }
}
