//! Time the DQN kernels: one minibatch forward+backward+Adam at B = 64 on [4, 256, 256, 2],
//! and a target forward of 8192 rows. Prints GFLOP/s.
use gprl_rl::nn::{Adam, Cache, Mlp};
use rand::{Rng, SeedableRng};
use std::time::Instant;

fn main() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let net = Mlp::new(4, &[256, 256], 2, &mut rng);
    let mut net2 = net.clone();
    let macs = (4 * 256 + 256 * 256 + 256 * 2) as f64;
    let x: Vec<f32> = (0..8192 * 4).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut cache = Cache::default();
    let t = Instant::now();
    for _ in 0..20 {
        net.forward(&x, 8192, &mut cache);
    }
    let s = t.elapsed().as_secs_f64() / 20.0;
    println!(
        "forward 8192 rows: {:.2} ms, {:.1} GFLOP/s",
        s * 1e3,
        2.0 * macs * 8192.0 / s / 1e9
    );
    let mut grad = vec![0.0f32; net.num_params()];
    let mut adam = Adam::new(net.num_params(), 1e-3);
    let go: Vec<f32> = (0..64 * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
    let t = Instant::now();
    let n = 500;
    for i in 0..n {
        net2.forward(&x[(i % 100) * 256..(i % 100) * 256 + 256], 64, &mut cache);
        net2.backward(&mut cache, &go, &mut grad);
        adam.step(&mut net2.params, &grad);
    }
    let s = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "fwd+bwd+adam B=64: {:.3} ms, {:.1} GFLOP/s (fwd+bwd flops)",
        s * 1e3,
        6.0 * macs * 64.0 / s / 1e9
    );
    let t = Instant::now();
    for _ in 0..n {
        adam.step(&mut net2.params, &grad);
    }
    println!(
        "adam alone: {:.3} ms",
        t.elapsed().as_secs_f64() / n as f64 * 1e3
    );
}
