//! Per-env-step cost of GP-Q on synthetic transitions, split into acting (Thompson draw) and
//! updating (TD targets + refit).
//!
//! A program rather than a criterion bench: it prints one JSON line in the format of its Python
//! peer, `tools/bench_gpytorch_gpq.py`, so the two are compared side by side (the criterion
//! benches of the same work are in `benches/gpq.rs`).
//!
//! Positional form (the SVGP thesis configuration, the same work as
//! tools/bench_gpytorch_gpq.py: M = 512, D = 5, refit every 32 steps, 30 Adam steps on
//! minibatches of 128, a Thompson draw per step):
//! `cargo bench -p gprl-rl --bench gpq_speed -- [STEPS] [M]`.
//!
//! Key = value form for other models, e.g. the thesis' LunarLander deep GP:
//! `cargo bench -p gprl-rl --bench gpq_speed -- model=dgp obs=8 actions=4 m=128 layers=4 units=9
//! s=10 train_s=1 batch=128 fit_batch=512 fit_batches=7 steps=1024 targets=refit lr=5e-3`.
use gprl_envs::{Obs, Space};
use gprl_rl::agent::{Agent, Mode, Transition};
use gprl_rl::gpq::{
    DgpModelConfig, GpqAgent, GpqConfig, GpqModelConfig, ModelKind, SvgpModelConfig, TargetMode,
};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // `cargo bench` passes `--bench` to every bench target; the rest are ours.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let mut cfg = GpqConfig {
        batch_size: 32,
        budget: 20_000,
        fit_batch_size: 128,
        fit_num_batches: 30,
        learning_rate: 1e-3,
        random_starts: 0,
        ..GpqConfig::default()
    };
    // The model keys (in any order; the model config is built after the arguments are read).
    let mut kind = ModelKind::Svgp;
    let mut num_inducing = 512usize;
    let mut dgp = DgpModelConfig::default();
    let mut steps = 640usize;
    let mut obs_dim = 4usize;
    let mut n_actions = 2usize;
    let mut positional = 0;
    for a in &args {
        match a.split_once('=') {
            None => {
                match positional {
                    0 => steps = a.parse()?,
                    1 => num_inducing = a.parse()?,
                    _ => return Err(format!("unexpected argument {a}").into()),
                }
                positional += 1;
            }
            Some((k, v)) => match k {
                "steps" => steps = v.parse()?,
                "m" => num_inducing = v.parse()?,
                "obs" => obs_dim = v.parse()?,
                "actions" => n_actions = v.parse()?,
                "model" => {
                    kind = match v {
                        "svgp" => ModelKind::Svgp,
                        "dgp" => ModelKind::Dgp,
                        _ => return Err(format!("model {v}: svgp or dgp").into()),
                    }
                }
                "layers" => dgp.hidden_layers = v.parse()?,
                "units" => dgp.hidden_units = v.parse()?,
                "s" => dgp.mc_samples = v.parse()?,
                "train_s" => dgp.train_mc_samples = Some(v.parse()?),
                "batch" => cfg.batch_size = v.parse()?,
                "fit_batch" => cfg.fit_batch_size = v.parse()?,
                "fit_batches" => cfg.fit_num_batches = v.parse()?,
                "lr" => cfg.learning_rate = v.parse()?,
                "targets" => {
                    cfg.targets = match v {
                        "fixed" => TargetMode::Fixed,
                        "refit" => TargetMode::Refit,
                        _ => return Err(format!("targets {v}: fixed or refit").into()),
                    }
                }
                _ => return Err(format!("unknown key {k}").into()),
            },
        }
    }
    let (lengthscale, signal_variance, noise_variance) = (0.693, 0.693, 0.693);
    cfg.model = match kind {
        ModelKind::Dgp => GpqModelConfig::Dgp(DgpModelConfig {
            num_inducing,
            lengthscale,
            signal_variance,
            noise_variance,
            ..dgp
        }),
        _ => GpqModelConfig::Svgp(SvgpModelConfig {
            num_inducing,
            lengthscale,
            signal_variance,
            noise_variance,
            ..SvgpModelConfig::default()
        }),
    };
    let mut agent = GpqAgent::new(cfg.clone(), obs_dim, &Space::Discrete { n: n_actions }, 0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let draw = |rng: &mut rand_chacha::ChaCha8Rng| -> Obs {
        let v: Vec<f64> = (0..obs_dim).map(|_| StandardNormal.sample(rng)).collect();
        Obs::from_slice(&v).expect("obs dims")
    };
    let mut obs = draw(&mut rng);
    let (mut t_act, mut t_update, mut t_first) = (0.0, 0.0, 0.0);
    let mut refits = 0usize;
    let t0 = Instant::now();
    for _ in 0..steps {
        let ta = Instant::now();
        let a = agent.act(&obs, Mode::Explore)?;
        t_act += ta.elapsed().as_secs_f64();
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
        let tu = Instant::now();
        let m = agent.update()?;
        let dt = tu.elapsed().as_secs_f64();
        if m.updated {
            if refits == 0 {
                t_first = dt;
            }
            refits += 1;
        }
        t_update += dt;
        obs = next;
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "{{\"impl\": \"gprl\", \"model\": \"{:?}\", \"M\": {}, \"steps\": {steps}, \"wall_s\": {wall:.3}, \
         \"s_per_step\": {:.6}, \"act_s_per_step\": {:.6}, \"refits\": {refits}, \
         \"s_per_refit\": {:.4}, \"first_refit_s\": {t_first:.4}}}",
        cfg.model.kind(),
        num_inducing,
        wall / steps as f64,
        t_act / steps as f64,
        if refits > 1 {
            (t_update - t_first) / (refits - 1) as f64
        } else {
            t_update
        },
    );
    Ok(())
}
