//! Steps per second of every registered env: `make(name)` (with its time limit), uniformly random
//! actions from a seeded `Space::sample`, resetting when an episode ends — the same loop as
//! `tools/bench_gym_envs.py` runs on Gymnasium. Run:
//! `cargo bench -p gprl-envs --bench envs`; criterion's `thrpt` line is steps per second.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gprl_envs::{make, registry::names, Env};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const STEPS: u64 = 1000;

fn bench_envs(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(STEPS));
    for name in names() {
        let mut env = make(name).expect("registered");
        let space = env.action_space();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        env.reset(Some(0)).expect("reset");
        let slow = name.starts_with("LunarLander");
        group.sample_size(if slow { 10 } else { 30 });
        group.bench_function(name, |b| {
            b.iter(|| {
                for _ in 0..STEPS {
                    let a = space.sample(&mut rng);
                    let s = env.step(&a).expect("step");
                    black_box(&s.obs);
                    if s.terminated || s.truncated {
                        env.reset(None).expect("reset");
                    }
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_envs);
criterion_main!(benches);
