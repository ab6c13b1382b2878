//! The planners' scalar-time kernels equal `gprl_gp`'s kernels (built through `KernelSpec`) on
//! 1-D inputs `t = dt · index`. (The periodic kernel here uses the CoRL 2022 / GPyTorch form
//! `exp(−2 sin²(π r/p)/ℓ²)`, i.e. GPflow's with lengthscale ℓ/2.)

use faer::Mat;
use gprl_control::priors::{TimeKernel, TimeKernelKind};
use gprl_gp::kernels::KernelSpec;

#[test]
fn time_kernels_match_gprl_gp() {
    let t1: Vec<f64> = (0..12).map(|i| 0.05 * i as f64).collect();
    let t2: Vec<f64> = (0..9).map(|i| 0.05 * (i + 4) as f64 + 0.013).collect();
    let x1 = Mat::from_fn(t1.len(), 1, |i, _| t1[i]);
    let x2 = Mat::from_fn(t2.len(), 1, |i, _| t2[i]);
    let (ls, var, period) = (0.3, 2.5, 0.7);
    for kind in [
        TimeKernelKind::Se,
        TimeKernelKind::Matern12,
        TimeKernelKind::Matern32,
        TimeKernelKind::Matern52,
        TimeKernelKind::Periodic,
    ] {
        let spec = match kind {
            TimeKernelKind::Se => KernelSpec::SquaredExponential {
                lengthscales: vec![ls],
                variance: Some(var),
            },
            TimeKernelKind::Matern12 => KernelSpec::Matern12 {
                lengthscales: vec![ls],
                variance: Some(var),
            },
            TimeKernelKind::Matern32 => KernelSpec::Matern32 {
                lengthscales: vec![ls],
                variance: Some(var),
            },
            TimeKernelKind::Matern52 => KernelSpec::Matern52 {
                lengthscales: vec![ls],
                variance: Some(var),
            },
            TimeKernelKind::Periodic => KernelSpec::Periodic {
                lengthscales: vec![ls / 2.0],
                period,
                variance: Some(var),
            },
            TimeKernelKind::White => unreachable!(),
        };
        let gp = spec.build().unwrap().k(x1.as_ref(), x2.as_ref()).unwrap();
        let tk = TimeKernel::new(kind, ls, var, period);
        assert_eq!(tk.spec(), Some(spec));
        let ours = Mat::from_fn(t1.len(), t2.len(), |i, j| tk.eval(t1[i], t2[j]));
        for i in 0..t1.len() {
            for j in 0..t2.len() {
                assert!(
                    (gp[(i, j)] - ours[(i, j)]).abs() < 1e-12,
                    "{kind:?} ({i},{j}): {} vs {}",
                    gp[(i, j)],
                    ours[(i, j)]
                );
            }
        }
    }
}
