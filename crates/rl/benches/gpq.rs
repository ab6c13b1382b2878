//! GP-Q's kernels of work at the thesis's CartPole configuration (SVGP, M = 512, D = 4 + 1
//! action input, refit every 32 steps: 30 Adam steps on minibatches of 128), timed with
//! criterion on one thread:
//! - `gpq/32_env_steps`: one refit cycle of the agent — 32 × (Thompson draw to act, observe,
//!   update), the last of which refits (TD targets + 30 SVGP Adam steps);
//! - `gpq/thompson_draw`: one joint posterior draw at the 2 actions of a state;
//! - `gpq/q_posterior_32_states`: the Q posterior (mean, variance) at both actions of 32 states,
//!   64 points in all, one state at a time (greedy evaluation's work).
//!
//! `cargo bench -p gprl-rl --bench gpq`. The side-by-side comparison with GPyTorch uses the
//! program `benches/gpq_speed.rs` (its output matches `tools/bench_gpytorch_gpq.py`).

use criterion::{criterion_group, criterion_main, Criterion};
use gprl_envs::{Obs, Space};
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::gpq::{GpqAgent, GpqConfig, GpqModelConfig, SvgpModelConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const M: usize = 512;
const OBS: usize = 4;

fn thesis_cfg() -> GpqConfig {
    GpqConfig {
        model: GpqModelConfig::Svgp(SvgpModelConfig {
            num_inducing: M,
            lengthscale: 0.693,
            signal_variance: 0.693,
            noise_variance: 0.693,
            ..SvgpModelConfig::default()
        }),
        batch_size: 32,
        budget: 20_000,
        fit_batch_size: 128,
        fit_num_batches: 30,
        learning_rate: 1e-3,
        random_starts: 0,
        ..GpqConfig::default()
    }
}

fn obs(rng: &mut ChaCha8Rng) -> Obs {
    let v: Vec<f64> = (0..OBS).map(|_| StandardNormal.sample(rng)).collect();
    Obs::from_slice(&v).expect("obs dims")
}

/// One env step of synthetic CartPole-shaped transitions; returns the next observation.
fn env_step(agent: &mut GpqAgent, o: Obs, rng: &mut ChaCha8Rng) -> Obs {
    let a = agent.act(&o, Mode::Explore).expect("act");
    let next = obs(rng);
    let term = rand::Rng::random::<f64>(rng) < 0.05;
    agent
        .observe(&Transition {
            obs: o,
            action: a,
            reward: 1.0,
            next_obs: next,
            terminated: term,
            truncated: false,
        })
        .expect("observe");
    agent.update().expect("update");
    next
}

fn bench_gpq(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut agent = GpqAgent::new(thesis_cfg(), OBS, &Space::Discrete { n: 2 }, 0).expect("agent");
    // warm up past the first refit (its model construction is a one-off)
    let mut o = obs(&mut rng);
    for _ in 0..64 {
        o = env_step(&mut agent, o, &mut rng);
    }
    let mut g = c.benchmark_group("gpq");
    g.sample_size(10);
    g.bench_function("32_env_steps", |b| {
        b.iter(|| {
            for _ in 0..32 {
                o = env_step(&mut agent, o, &mut rng);
            }
        })
    });
    let s = obs(&mut rng);
    g.bench_function("thompson_draw", |b| {
        b.iter(|| agent.act(&s, Mode::Explore).expect("act"))
    });
    let states: Vec<Obs> = (0..32).map(|_| obs(&mut rng)).collect();
    g.bench_function("q_posterior_32_states", |b| {
        b.iter(|| {
            for s in &states {
                agent.q_values(s).expect("q");
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench_gpq);
criterion_main!(benches);
