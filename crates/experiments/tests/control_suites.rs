//! The control suites of `gprl compare` (black-box method × function, MPC method × prior) on
//! small grids: the tables have one row per cell, in order, with the fields the reports read.

use gprl_control::blackbox::TestFunction;
use gprl_control::priors::PriorKind;
use gprl_control::Method;
use gprl_experiments::control_compare::{
    compare_blackbox, compare_mpc, CompareBlackboxConfig, CompareMpcConfig,
};

#[test]
fn compare_suites_return_tables() {
    let bb = compare_blackbox(&CompareBlackboxConfig {
        functions: vec![TestFunction::Rastrigin, TestFunction::Himmelblau],
        methods: vec![Method::Lbps, Method::Cem],
        seeds: 3,
        iters: 10,
        ..CompareBlackboxConfig::default()
    })
    .unwrap();
    assert_eq!(bb.rows.len(), 4);
    assert!(bb
        .rows
        .iter()
        .all(|r| r.final_costs.len() == 3 && r.median_cost_trace.len() == 10));
    assert_eq!(
        (bb.rows[0].function.as_str(), bb.rows[1].method.as_str()),
        ("rastrigin", "cem")
    );
    let mpc = compare_mpc(&CompareMpcConfig {
        methods: vec![Method::Mppi, Method::Lbps],
        priors: vec![PriorKind::Independent, PriorKind::GpSe],
        episodes: 2,
        max_steps: Some(10),
        warmstart_iters: 3,
        jobs: 2,
        ..CompareMpcConfig::default()
    })
    .unwrap();
    assert_eq!(mpc.rows.len(), 4);
    assert!(mpc
        .rows
        .iter()
        .all(|r| r.returns.len() == 2 && r.actions_first_episode.len() == 10));
    assert_eq!(
        (mpc.rows[1].method.as_str(), mpc.rows[1].prior.as_str()),
        ("mppi", "gp-se")
    );
    let json = serde_json::to_string(&mpc).unwrap();
    assert!(json.contains("mean_step_ms"));
}
