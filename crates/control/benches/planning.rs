//! One MPC planning step (K = 64, H = 30, true dynamics on env snapshots, one thread):
//! - Pendulum-v1: MPPI with the independent prior (the pytorch-mppi comparison, see
//!   `tools/bench_pytorch_mppi.py`) and LBPS with the GP-SE prior (2 iterations per step);
//! - LunarLanderContinuous-v3 (time limit 1000) from step 100 of seed 0's heuristic descent:
//!   MPPI with the independent prior, per physics engine (box2d-rs only with
//!   `--features gprl-envs/box2d-rs`) on one thread, and Box2D 2.3 on two rollout threads:
//!   64 snapshots and 1920 env steps per planning step.

use criterion::{criterion_group, criterion_main, Criterion};
use gprl_control::dynamics::EnvDynamics;
use gprl_control::mpc::{PlanConfig, Planner};
use gprl_control::priors::PriorKind;
use gprl_control::Method;
use gprl_envs::lunar_lander::{heuristic, Engine, LunarLander, LunarLanderConfig};
use gprl_envs::{Env, TimeLimit};

fn planning_step(c: &mut Criterion) {
    for (m, p, name) in [
        (Method::Mppi, PriorKind::Independent, "mppi_independent"),
        (Method::Lbps, PriorKind::GpSe, "lbps_gp_se"),
    ] {
        let mut env = gprl_envs::make("Pendulum-v1").unwrap();
        env.reset(Some(0)).unwrap();
        let mut cfg = PlanConfig::new("Pendulum-v1", m, p);
        cfg.warmstart_iters = 10;
        let model = EnvDynamics::new(&*env).unwrap();
        let mut planner = Planner::new(&cfg, &model, 0).unwrap();
        planner.warm_start(&model).unwrap();
        c.bench_function(&format!("planning_step/pendulum/{name}"), |b| {
            b.iter(|| planner.step(&model).unwrap());
        });
    }

    let mut group = c.benchmark_group("planning_step/lunar_continuous");
    group.sample_size(10);
    let runs = Engine::available()
        .iter()
        .map(|&e| (e, 1))
        .chain([(Engine::Box2d23, 2)]);
    for (engine, threads) in runs {
        let cfg = LunarLanderConfig {
            continuous: true,
            ..Default::default()
        };
        let lander = LunarLander::with_engine(cfg, engine).unwrap();
        let mut env = TimeLimit::new(lander, 1000).unwrap();
        let mut obs = env.reset(Some(0)).unwrap();
        for _ in 0..100 {
            obs = env.step(&heuristic(&obs, true)).unwrap().obs;
        }
        let mut cfg = PlanConfig::new(
            "LunarLanderContinuous-v3",
            Method::Mppi,
            PriorKind::Independent,
        );
        cfg.warmstart_iters = 2;
        cfg.threads = threads;
        let model = EnvDynamics::new(&env).unwrap();
        let mut planner = Planner::new(&cfg, &model, 0).unwrap();
        planner.warm_start(&model).unwrap();
        let id = format!("mppi_independent/{}/threads{threads}", engine.name());
        group.bench_function(id, |b| {
            b.iter(|| planner.step(&model).unwrap());
        });
    }
    group.finish();
}

criterion_group!(benches, planning_step);
criterion_main!(benches);
