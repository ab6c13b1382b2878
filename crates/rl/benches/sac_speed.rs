//! One SAC gradient step at the shapes of RL-Zoo's Pendulum-v1 preset (3 observations, 1 action,
//! [256, 256] ReLU actor and twin critics, batch 256, learned α), and the same step's
//! floating-point work (the dense products' multiply-adds, counted per layer), so that criterion
//! reports it in FLOP/s (`elem/s`).
//!
//! `cargo bench -p gprl-rl --bench sac_speed`; on a loaded machine, the thread's CPU time per
//! step instead (`/proc/thread-self/schedstat`, Linux):
//! `SAC_SPEED_STEPS=500 cargo bench -p gprl-rl --bench sac_speed`. The core's f32 FMA peak to
//! set it against: `cd tools/faer_avx512_check && cargo run --release`.
use criterion::{criterion_group, Criterion, Throughput};
use gprl_envs::{Action, Obs, Space};
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::sac::{Sac, SacConfig, Schedule};

/// Flops of one gradient step for `obs`, `act`, hidden widths `h` and batch `b`: the actor's
/// forward on `s` and `s'`, the targets' and critics' forwards, the critics' weight and data
/// gradients, the critics' forward at ã and the input gradient of each row through the one
/// critic that attains the minimum, the actor's weight and data gradients (a product of
/// `[b, i] × [i, o]` is `2 b i o`).
pub fn step_flops(obs: usize, act: usize, h: &[usize], b: usize, n_critics: usize) -> u64 {
    let layers = |inp: usize, out: usize| {
        let mut dims = vec![inp];
        dims.extend_from_slice(h);
        dims.push(out);
        dims.windows(2)
            .map(|w| (w[0] * w[1]) as u64)
            .collect::<Vec<_>>()
    };
    let actor = layers(obs, 2 * act);
    let critic = layers(obs + act, 1);
    let all = |l: &[u64]| l.iter().sum::<u64>();
    let but_first = |l: &[u64]| l[1..].iter().sum::<u64>();
    let n = n_critics as u64;
    let macs = 2 * all(&actor) // actor forward at s and s'
        + n * all(&critic) // targets at (s', a')
        + n * (all(&critic) + all(&critic) + but_first(&critic)) // critics: forward, dW, dX
        + n * all(&critic) + all(&critic) // critics at ã: forward, input gradient
        + all(&actor) + but_first(&actor); // actor: dW, dX
    2 * macs * b as u64
}

fn agent() -> Sac {
    let cfg = SacConfig {
        learning_rate: Schedule::Constant(1e-3),
        total_timesteps: 20_000,
        ..SacConfig::default()
    };
    let space = Space::Box {
        low: vec![-2.0],
        high: vec![2.0],
    };
    let mut agent = Sac::new(cfg, 3, &space, 0).unwrap();
    for k in 0..2000 {
        let x = (k as f64 * 0.37).sin();
        let obs = Obs::from([x, (k as f64 * 0.11).cos(), x * 3.0]);
        let action = agent.act(&obs, Mode::Explore).unwrap();
        let Action::Continuous(_) = action else {
            unreachable!()
        };
        agent
            .observe(&Transition {
                obs,
                action,
                reward: -x * x,
                next_obs: Obs::from([x * 0.9, 0.2, 1.0]),
                terminated: false,
                truncated: k % 200 == 199,
            })
            .unwrap();
    }
    agent
}

const FLOPS: fn() -> u64 = || step_flops(3, 1, &[256, 256], 256, 2);

fn bench(c: &mut Criterion) {
    let mut agent = agent();
    let mut g = c.benchmark_group("sac_pendulum_zoo");
    g.throughput(Throughput::Elements(FLOPS()));
    g.bench_function("gradient_step", |b| b.iter(|| agent.train(1).unwrap()));
    g.finish();
}

/// This thread's CPU seconds so far (`/proc/thread-self/schedstat`: nanoseconds on the CPU).
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

criterion_group!(benches, bench);

fn main() {
    if let Some(n) = std::env::var("SAC_SPEED_STEPS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let mut agent = agent();
        agent.train(20).unwrap(); // warm-up
        let (c0, t0) = (thread_cpu_s(), std::time::Instant::now());
        agent.train(n).unwrap();
        let wall = t0.elapsed().as_secs_f64() / n as f64;
        let cpu = thread_cpu_s().zip(c0).map(|(a, b)| (a - b) / n as f64);
        let f = FLOPS() as f64;
        println!(
            "sac gradient step (Pendulum zoo shapes): {:.1} MFLOP; wall {:.3} ms ({:.1} GFLOP/s); \
             thread CPU {} ms ({} GFLOP/s)",
            f * 1e-6,
            wall * 1e3,
            f / wall * 1e-9,
            cpu.map_or("n/a".into(), |c| format!("{:.3}", c * 1e3)),
            cpu.map_or("n/a".into(), |c| format!("{:.1}", f / c * 1e-9)),
        );
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
