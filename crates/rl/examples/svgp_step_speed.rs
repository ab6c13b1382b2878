//! Time one `gprl_gp::svgp::Svgp::step` (Adam on a minibatch) at M = 512, B = 128, D = 5, and
//! one Thompson draw at 2 points through the GP-Q adapter.
use faer::Mat;
use gprl_gp::svgp::{InducingInit, Svgp, SvgpConfig};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let m: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(512);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let n = 2000;
    let x: Mat<f64> = Mat::from_fn(n, 5, |_, _| StandardNormal.sample(&mut rng));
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
    let t = Instant::now();
    let k = 20;
    for _ in 0..k {
        gp.step(xb, &y[..128], n)?;
    }
    println!(
        "Svgp::step M={m} B=128 D=5: {:.1} ms",
        t.elapsed().as_secs_f64() / k as f64 * 1e3
    );
    Ok(())
}
