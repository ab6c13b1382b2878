//! One MPC planning step on Pendulum-v1 (K = 64, H = 30, true dynamics on env snapshots, one
//! thread): MPPI with the independent prior (the pytorch-mppi comparison, see
//! `tools/bench_pytorch_mppi.py`) and LBPS with the GP-SE prior (2 iterations per step).

use criterion::{criterion_group, criterion_main, Criterion};
use gprl_control::dynamics::EnvDynamics;
use gprl_control::mpc::{PlanConfig, Planner};
use gprl_control::priors::PriorKind;
use gprl_control::Method;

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
}

criterion_group!(benches, planning_step);
criterion_main!(benches);
