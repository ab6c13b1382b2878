//! Per-env-step cost of GP-Q (SVGP) at the thesis configuration on synthetic transitions — the
//! same work as tools/bench_gpytorch_gpq.py (M = 512, D = 5, refit every 32 steps, 30 Adam steps
//! on minibatches of 128, Thompson draw per step). `--example gpq_speed -- [STEPS] [M]`
use gprl_envs::{Obs, Space};
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::gpq::{GpqAgent, GpqConfig};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(640);
    let m: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(512);
    let cfg = GpqConfig {
        num_inducing: m,
        batch_size: 32,
        budget: 20_000,
        fit_batch_size: 128,
        fit_num_batches: 30,
        learning_rate: 1e-3,
        random_starts: 0,
        lengthscale: 0.693,
        signal_variance: 0.693,
        noise_variance: 0.693,
        ..GpqConfig::default()
    };
    let mut agent = GpqAgent::new(cfg, 4, &Space::Discrete { n: 2 }, 0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let draw = |rng: &mut rand_chacha::ChaCha8Rng| -> Obs {
        let v: Vec<f64> = (0..4).map(|_| StandardNormal.sample(rng)).collect();
        Obs::from_slice(&v).expect("4 dims")
    };
    let mut obs = draw(&mut rng);
    let t0 = Instant::now();
    for _ in 0..steps {
        let a = agent.act(&obs, Mode::Explore)?;
        let next = draw(&mut rng);
        let term = rand::Rng::random::<f64>(&mut rng) < 0.05;
        agent.observe(&Transition {
            obs,
            action: a,
            reward: 1.0,
            next_obs: next,
            terminated: term,
            truncated: false,
        })?;
        agent.update()?;
        obs = next;
    }
    let wall = t0.elapsed().as_secs_f64();
    println!("{{\"impl\": \"gprl\", \"M\": {m}, \"steps\": {steps}, \"wall_s\": {wall}, \"s_per_step\": {}}}", wall / steps as f64);
    Ok(())
}
