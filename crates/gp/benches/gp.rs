//! Kernels of work of the `gp` crate, timed with criterion (one thread, `Par::Seq`):
//! - exact GP: negative log marginal likelihood + gradient at N = 500 and N = 2000 (D = 5);
//! - SVGP: one Adam step (minibatch ELBO + full gradient + update) at M = 512 and M = 128,
//!   B = 128, D = 5;
//! - deep GP: one Adam step, 4 layers (3 hidden of 5 units + output), M = 128 per unit,
//!   B = 128, D = 5, S = 10 Monte Carlo samples.
//!
//! The same steps in GPyTorch: `tools/bench_gpytorch.py`. Run with
//! `cargo bench -p gprl-gp --bench gp`; with `GPRL_BENCH_CPU=1` criterion times the thread's CPU
//! time (from `/proc/thread-self/schedstat`, Linux) instead of wall-clock time, which is what to
//! compare on a machine shared with other jobs.

use criterion::{criterion_group, criterion_main, Criterion};
use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::exact::{ExactGp, ExactGpSpec};
use gprl_gp::svgp::{InducingInit, Svgp, SvgpConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// CPU time of the calling thread in seconds (Linux `schedstat`: ns on CPU), if available.
fn thread_cpu() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace()
        .next()?
        .parse::<f64>()
        .ok()
        .map(|ns| ns * 1e-9)
}

/// Times `f` by wall clock, or by thread CPU time when `GPRL_BENCH_CPU` is set.
fn run<F: FnMut()>(b: &mut criterion::Bencher<'_>, mut f: F) {
    if std::env::var_os("GPRL_BENCH_CPU").is_some() && thread_cpu().is_some() {
        b.iter_custom(|iters| {
            let c0 = thread_cpu().unwrap_or(0.0);
            for _ in 0..iters {
                f();
            }
            std::time::Duration::from_secs_f64((thread_cpu().unwrap_or(0.0) - c0).max(0.0))
        });
    } else {
        b.iter(f);
    }
}

fn data(n: usize, d: usize, seed: u64) -> (Mat<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| rng.random_range(-2.0..2.0));
    let y = (0..n)
        .map(|i| {
            (0..d)
                .map(|k| (x[(i, k)] * (1.0 + k as f64 * 0.3)).sin())
                .sum::<f64>()
                + 0.1 * rng.random_range(-1.0f64..1.0)
        })
        .collect();
    (x, y)
}

fn bench_exact(c: &mut Criterion) {
    for &n in &[500usize, 2000] {
        let (x, y) = data(n, 5, 1);
        let gp =
            ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(5, 0.1)).expect("exact GP");
        c.bench_function(&format!("exact_mll_grad_n{n}_d5"), |b| {
            run(b, || {
                gp.objective().expect("objective");
            })
        });
    }
}

fn bench_svgp(c: &mut Criterion) {
    let (x, y) = data(2048, 5, 2);
    for &m in &[512usize, 128] {
        let cfg = SvgpConfig {
            num_inducing: m,
            inducing_init: InducingInit::RandomSubset,
            ..SvgpConfig::default()
        };
        let mut gp = Svgp::new(&cfg, x.as_ref(), &y).expect("svgp");
        let xb = x.subrows(0, 128).to_owned();
        let yb = y[..128].to_vec();
        c.bench_function(&format!("svgp_adam_step_m{m}_b128_d5"), |b| {
            run(b, || {
                gp.step(xb.as_ref(), &yb, 2048).expect("step");
            })
        });
    }
}

fn bench_dgp(c: &mut Criterion) {
    let (x, y) = data(2048, 5, 3);
    let cfg = DeepGpConfig {
        num_layers: 4,
        hidden_units: 5,
        num_inducing: 128,
        num_samples: 10,
        inducing_init: InducingInit::RandomSubset,
        ..DeepGpConfig::default()
    };
    let mut gp = DeepGp::new(&cfg, x.as_ref(), &y).expect("dgp");
    let xb = x.subrows(0, 128).to_owned();
    let yb = y[..128].to_vec();
    c.bench_function("dgp_adam_step_l4_h5_m128_b128_s10", |b| {
        run(b, || {
            gp.step(xb.as_ref(), &yb, 2048).expect("step");
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = bench_svgp, bench_dgp, bench_exact
}
criterion_main!(benches);
