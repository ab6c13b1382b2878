//! Pendulum-v1 MPC against the pytorch-mppi peer (fixture written by
//! `tools/bench_pytorch_mppi.py`: pytorch-mppi's MPPI with Gymnasium's Pendulum dynamics as the
//! model, K = 64, H = 30, λ = 1, σ = 1, seeds 0..9).

use gprl_control::mpc::{plan, PlanConfig};
use gprl_control::priors::PriorKind;
use gprl_control::Method;
use gprl_envs::Env;
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    initial_states: Vec<Vec<f64>>,
    mean_return: f64,
}

fn fixture() -> Fixture {
    let s = include_str!("fixtures/pytorch_mppi_pendulum.json");
    serde_json::from_str(s).unwrap()
}

#[test]
fn same_episodes_as_the_peer() {
    let fx = fixture();
    for (seed, st) in fx.initial_states.iter().enumerate() {
        let mut env = gprl_envs::make("Pendulum-v1").unwrap();
        env.reset(Some(seed as u64)).unwrap();
        let ours = env.state();
        assert!(
            (ours[0] - st[0]).abs() < 1e-12 && (ours[1] - st[1]).abs() < 1e-12,
            "seed {seed}: {ours:?} vs {st:?}"
        );
    }
}

#[test]
fn lbps_gp_prior_matches_or_beats_pytorch_mppi_and_is_smoother_than_mppi() {
    let fx = fixture();
    let mut lbps = PlanConfig::new("Pendulum-v1", Method::Lbps, PriorKind::GpSe);
    lbps.episodes = 10;
    lbps.method.lbps_delta = 0.5;
    lbps.initial_states = Some(fx.initial_states.clone());
    let l = plan(&lbps).unwrap();
    let mut mppi = PlanConfig::new("Pendulum-v1", Method::Mppi, PriorKind::Independent);
    mppi.episodes = 10;
    mppi.initial_states = Some(fx.initial_states.clone());
    let m = plan(&mppi).unwrap();
    eprintln!(
        "LBPS+GP-SE: return {:.1}, Sm {:.2}; MPPI+independent: return {:.1}, Sm {:.2}; pytorch-mppi: {:.1}",
        l.mean_return, l.mean_smoothness, m.mean_return, m.mean_smoothness, fx.mean_return
    );
    assert!(
        l.mean_return >= fx.mean_return,
        "LBPS {} vs pytorch-mppi {}",
        l.mean_return,
        fx.mean_return
    );
    assert!(l.mean_smoothness < m.mean_smoothness);
}
