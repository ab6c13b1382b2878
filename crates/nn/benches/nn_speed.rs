//! The DQN kernels (formerly `crates/rl/examples/nn_speed.rs`): on `[4, 256, 256, 2]` in f32,
//! a target forward of 8192 rows, one minibatch forward + backward + Adam at B = 64, Adam
//! alone; plus the gradient-penalty pass of a LayerNorm/ELU critic at B = 256, and CSIL's
//! stationary head (`hetstattri`: k = 8, F = 64, d = 1, the csil suite's Pendulum policy) forward
//! and forward + backward at B = 512 (a step's demonstration + online minibatch).
//!
//! `cargo bench -p gprl-nn --bench nn_speed`
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gprl_nn::{
    Activation, Adam, Cache, GradientPenalty, LayerSpec, Mlp, StationaryCache, StationaryHead,
    StationaryShape,
};
use rand::{Rng, SeedableRng};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let net: Mlp = Mlp::new(4, &[256, 256], 2, &mut rng).unwrap();
    let macs = (4 * 256 + 256 * 256 + 256 * 2) as u64;
    let x: Vec<f32> = (0..8192 * 4).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut cache = Cache::default();
    let mut g = c.benchmark_group("dqn_mlp_f32");
    g.throughput(Throughput::Elements(2 * macs * 8192));
    g.bench_function("forward_8192", |b| {
        b.iter(|| {
            net.forward(black_box(&x), 8192, &mut cache).unwrap();
        })
    });
    let mut net2 = net.clone();
    let mut grad = vec![0.0f32; net.num_params()];
    let mut adam = Adam::new(net.num_params(), 1e-3);
    let go: Vec<f32> = (0..64 * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
    g.throughput(Throughput::Elements(6 * macs * 64));
    let mut i = 0;
    g.bench_function("fwd_bwd_adam_64", |b| {
        b.iter(|| {
            i = (i + 1) % 100;
            net2.forward(&x[i * 256..i * 256 + 256], 64, &mut cache)
                .unwrap();
            net2.backward(&mut cache, &go, &mut grad).unwrap();
            adam.step(&mut net2.params, &grad).unwrap();
        })
    });
    g.throughput(Throughput::Elements(net.num_params() as u64));
    g.bench_function("adam", |b| {
        b.iter(|| adam.step(&mut net2.params, black_box(&grad)).unwrap())
    });
    g.finish();

    let critic: Mlp = Mlp::from_specs(
        8,
        &[
            LayerSpec::new(256, Activation::ELU).with_layer_norm(),
            LayerSpec::new(256, Activation::ELU).with_layer_norm(),
            LayerSpec::new(1, Activation::Identity),
        ],
        &mut rng,
    )
    .unwrap();
    let xs: Vec<f32> = (0..256 * 8).map(|_| rng.random_range(-1.0..1.0)).collect();
    let ones = vec![1.0f32; 256];
    let mut gp = vec![0.0f32; critic.num_params()];
    c.bench_function("critic_ln_elu_gradient_penalty_256", |b| {
        b.iter(|| {
            critic
                .gradient_penalty(
                    &xs,
                    256,
                    &ones,
                    GradientPenalty::OneCentered,
                    &mut cache,
                    &mut gp,
                )
                .unwrap()
        })
    });

    let shape = StationaryShape {
        inputs: 8,
        features: 64,
        actions: 1,
    };
    let mut head: StationaryHead = StationaryHead::new(shape, &mut rng).unwrap();
    // ℓ near 0 so that the features vary (the init's −5 makes them almost constant).
    for p in &mut head.params[8 * 32..8 * 32 + 8] {
        *p = 0.0;
    }
    let rows = 512;
    let hx: Vec<f32> = (0..rows * 8).map(|_| rng.random_range(-1.0..1.0)).collect();
    let dm: Vec<f32> = (0..rows).map(|_| rng.random_range(-1.0..1.0)).collect();
    let ds: Vec<f32> = (0..rows).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut hc = StationaryCache::default();
    let mut hg = vec![0.0f32; head.num_params()];
    let mut hgx = vec![0.0f32; rows * 8];
    // multiply-adds: z, the mean, L_cᵀφ (F² per row as a dense product); the reverse ≈ 2× that
    let head_macs = (8 * 32 + 64 + 64 * 64) as u64 * rows as u64;
    let mut g = c.benchmark_group("csil_stationary_head_f32");
    g.throughput(Throughput::Elements(2 * head_macs));
    g.bench_function("forward_512", |b| {
        b.iter(|| head.forward(black_box(&hx), rows, &mut hc).unwrap())
    });
    g.throughput(Throughput::Elements(6 * head_macs));
    g.bench_function("forward_backward_512", |b| {
        b.iter(|| {
            head.forward(black_box(&hx), rows, &mut hc).unwrap();
            head.backward(&mut hc, &dm, &ds, true, &mut hg, &mut hgx)
                .unwrap();
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
