//! Steps per second of every registered env: `make(name)` (with its time limit), uniformly random
//! actions from a seeded `Space::sample`, resetting when an episode ends — the same loop as
//! `tools/bench_gym_envs.py` runs on Gymnasium. Run:
//! `cargo bench -p gprl-envs --bench envs`; criterion's `thrpt` line is steps per second.
//!
//! `lunar_engine/*`: the same loop on LunarLander without the time limit, per physics engine
//! (box2d-rs only with `--features box2d-rs`), and `lunar_snapshot/*`: one snapshot
//! (`boxed_clone`) of an episode at step 150 (docs/design/lunar-engine.md).

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gprl_envs::lunar_lander::{heuristic, Engine, LunarLander, LunarLanderConfig};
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

fn lander(engine: Engine, continuous: bool) -> LunarLander {
    let cfg = LunarLanderConfig {
        continuous,
        ..Default::default()
    };
    LunarLander::with_engine(cfg, engine).expect("valid config")
}

fn bench_lunar_engines(c: &mut Criterion) {
    let mut group = c.benchmark_group("lunar_engine");
    group.throughput(Throughput::Elements(STEPS));
    group.sample_size(10);
    for &engine in Engine::available() {
        for continuous in [false, true] {
            let mut env = lander(engine, continuous);
            let space = env.action_space();
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            env.reset(Some(0)).expect("reset");
            let id = format!(
                "{}/{}",
                engine.name(),
                if continuous { "continuous" } else { "discrete" }
            );
            group.bench_function(id, |b| {
                b.iter(|| {
                    for _ in 0..STEPS {
                        let a = space.sample(&mut rng);
                        let s = env.step(&a).expect("step");
                        black_box(&s.obs);
                        if s.terminated {
                            env.reset(None).expect("reset");
                        }
                    }
                })
            });
        }
    }
    group.finish();

    let mut group = c.benchmark_group("lunar_snapshot");
    group.sample_size(10);
    for &engine in Engine::available() {
        let mut env = lander(engine, true);
        let mut obs = env.reset(Some(0)).expect("reset");
        for _ in 0..150 {
            obs = env.step(&heuristic(&obs, true)).expect("step").obs;
        }
        group.bench_function(format!("{}/step150", engine.name()), |b| {
            b.iter(|| black_box(env.boxed_clone()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_envs, bench_lunar_engines);
criterion_main!(benches);
