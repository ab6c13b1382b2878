//! Time one `gprl_gp::svgp::Svgp::step` (Adam on a minibatch) at M = 512, B = 128, D = 5, and the
//! non-refit work GP-Q does per environment step through its SVGP adapter
//! (`gprl_rl::gpq_models`): one Thompson draw (joint posterior draw at the 2 actions of a state),
//! the TD-target prediction at 64 points done once per 32 steps, and the `Kzz` refactorisation
//! after each refit. `--example svgp_step_speed -- [M]` (median of repeats, wall clock).
use faer::Mat;
use gprl_gp::svgp::{InducingInit, Svgp, SvgpConfig};
use gprl_rl::gpq::{GpqConfig, ModelKind};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    v[reps / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let m: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(512);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let n = 2000;
    let d = 5;
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| StandardNormal.sample(&mut rng));
    let y: Vec<f64> = (0..n).map(|i| x[(i, 0)].sin()).collect();
    let cfg = SvgpConfig {
        num_inducing: m,
        lr: 1e-3,
        inducing_init: InducingInit::StandardNormal,
        ..SvgpConfig::default()
    };
    let mut gp = Svgp::new(&cfg, x.as_ref(), &y)?;
    let xb = x.as_ref().subrows(0, 128);
    gp.step(xb, &y[..128], n)?;
    let mut err = None;
    let step = median_ms(
        || {
            if let Err(e) = gp.step(xb, &y[..128], n) {
                err = Some(e);
            }
        },
        21,
    );
    if let Some(e) = err {
        return Err(e.into());
    }
    println!("Svgp::step M={m} B=128 D={d}: {step:.2} ms");

    // GP-Q's adapter with the thesis settings (as examples/gpq_speed.rs)
    let gcfg = GpqConfig {
        model: ModelKind::Svgp,
        num_inducing: m,
        learning_rate: 1e-3,
        lengthscale: 0.693,
        signal_variance: 0.693,
        noise_variance: 0.693,
        ..GpqConfig::default()
    };
    let xr: Vec<f64> = (0..n)
        .flat_map(|i| (0..d).map(move |k| (i, k)))
        .map(|(i, k)| x[(i, k)])
        .collect();
    let mut model = gprl_rl::gpq_models::build(&gcfg, d, &xr, &y, 0)?;
    let xs: Vec<f64> = xr[..128 * d].to_vec();
    model.step(&xs, &y[..128], n)?;
    let two = &xr[..2 * d];
    let sixty_four = &xr[..64 * d];
    let mut draw_rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // first draw after a step refactors Kzz
    let mut fails = 0usize;
    let refactor = median_ms(
        || {
            if model.step(&xs, &y[..128], n).is_err() {
                fails += 1;
            }
            if model.sample_joint(two, &mut draw_rng).is_err() {
                fails += 1;
            }
        },
        5,
    ) - step;
    let draw = median_ms(
        || {
            if model.sample_joint(two, &mut draw_rng).is_err() {
                fails += 1;
            }
        },
        201,
    );
    let targets = median_ms(
        || {
            if model.predict(sixty_four).is_err() {
                fails += 1;
            }
        },
        51,
    );
    if fails > 0 {
        return Err(format!("{fails} adapter calls failed").into());
    }
    println!(
        "GP-Q adapter M={m}: Thompson draw (2 points) {draw:.3} ms; TD-target prediction (64 \
         points) {targets:.3} ms; first draw after a step (Kzz refactor) ≈ {refactor:.2} ms"
    );
    println!(
        "non-refit cost per env step ≈ draw + targets/32 + refactor/32 = {:.3} ms; refit share \
         30/32 × step = {:.2} ms",
        draw + targets / 32.0 + refactor / 32.0,
        30.0 / 32.0 * step
    );
    Ok(())
}
