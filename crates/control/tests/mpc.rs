//! MPC on the true dynamics (env snapshots): Pendulum swing-up, smoothness of the GP prior,
//! determinism, the other environments, policy search and config errors.

use gprl_control::mpc::{plan, time_shift_figure, PlanConfig, TimeShiftConfig};
use gprl_control::policy_search::{policy_search, FeatureKind, PolicySearchConfig};
use gprl_control::priors::PriorKind;
use gprl_control::{ControlError, Method, MethodConfig};

#[test]
fn lbps_with_gp_prior_swings_up_pendulum_and_is_smoother_than_mppi() {
    let lbps = plan(&PlanConfig::new(
        "Pendulum-v1",
        Method::Lbps,
        PriorKind::GpSe,
    ))
    .unwrap();
    let mppi = plan(&PlanConfig::new(
        "Pendulum-v1",
        Method::Mppi,
        PriorKind::Independent,
    ))
    .unwrap();
    let (l, m) = (&lbps.episodes[0], &mppi.episodes[0]);
    assert_eq!(l.length, 200);
    // swung up and balanced: the last 50 steps near upright (reward close to 0)
    let th_ok = l.episode_return > -200.0;
    assert!(th_ok, "LBPS return {}", l.episode_return);
    assert!(
        l.smoothness < m.smoothness,
        "Sm LBPS {} vs MPPI {}",
        l.smoothness,
        m.smoothness
    );
    assert_eq!(l.alpha.len(), 200);
    assert!(l
        .alpha
        .iter()
        .all(|a| a.is_some_and(|a| (1e-5..=500.0).contains(&a))));
    assert!(l.ess.iter().all(|e| (1.0..=64.0 + 1e-9).contains(e)));
    assert!(l.actions.iter().all(|a| a[0].abs() <= 2.0));
}

#[test]
fn balancing_from_near_upright_keeps_costs_small() {
    let mut cfg = PlanConfig::new("Pendulum-v1", Method::Cem, PriorKind::GpMatern52);
    cfg.initial_states = Some(vec![vec![0.3, 0.0]]);
    cfg.max_steps = Some(60);
    cfg.samples = 32;
    cfg.horizon = 15;
    cfg.warmstart_iters = 10;
    let r = plan(&cfg).unwrap();
    assert_eq!(r.episodes[0].length, 60);
    assert!(r.mean_return > -5.0, "return {}", r.mean_return);
}

#[test]
fn same_seed_same_actions_and_threads_do_not_change_results() {
    let mut cfg = PlanConfig::new("Pendulum-v1", Method::Icem, PriorKind::Coloured);
    cfg.max_steps = Some(30);
    cfg.samples = 32;
    cfg.warmstart_iters = 5;
    let a = plan(&cfg).unwrap();
    let b = plan(&cfg).unwrap();
    assert_eq!(a.episodes[0].actions, b.episodes[0].actions);
    cfg.threads = 2;
    let c = plan(&cfg).unwrap();
    assert_eq!(a.episodes[0].actions, c.episodes[0].actions);
}

#[test]
fn every_method_and_prior_runs_on_every_continuous_env() {
    for env in [
        "Pendulum-v1",
        "MountainCarContinuous-v0",
        "CartPoleSwingUp-v0",
        "LunarLanderContinuous-v3",
    ] {
        for (m, p) in [
            (Method::Mppi, PriorKind::Independent),
            (Method::Lbps, PriorKind::GpSe),
            (Method::Reps, PriorKind::GpMatern12),
            (Method::Essps, PriorKind::GpPeriodic),
            (Method::Ais, PriorKind::GpMatern32),
            (Method::Icem, PriorKind::Coloured),
        ] {
            let mut cfg = PlanConfig::new(env, m, p);
            cfg.samples = 16;
            cfg.horizon = 8;
            cfg.max_steps = Some(6);
            cfg.warmstart_iters = 2;
            let r = plan(&cfg).unwrap_or_else(|e| panic!("{env} {m} {p:?}: {e}"));
            assert!(r.mean_return.is_finite());
            assert!(r.episodes[0].length >= 1);
        }
    }
}

#[test]
fn policy_search_improves_the_pendulum_return() {
    // open-loop swing-up over 3 s from seed 0's hanging start
    let mut cfg = PolicySearchConfig::new(MethodConfig::new(Method::Lbps));
    cfg.iters = 100;
    cfg.n_features = 10;
    cfg.episode_steps = Some(60);
    cfg.features = FeatureKind::Fourier;
    let r = policy_search(&cfg).unwrap();
    assert_eq!(r.actions.len(), 60);
    assert_eq!(r.trace.len(), 100);
    assert!(
        r.final_return > r.return_trace[0] + 50.0,
        "{} vs {}",
        r.final_return,
        r.return_trace[0]
    );
    cfg.features = FeatureKind::Rbf;
    cfg.iters = 10;
    let r = policy_search(&cfg).unwrap();
    assert!(r.final_return.is_finite() && r.smoothness.is_finite());
}

#[test]
fn time_shift_figure_data_is_consistent() {
    let fig = time_shift_figure(&TimeShiftConfig::default()).unwrap();
    assert_eq!(fig.t_new.len(), fig.mean_new.len());
    let k = 10;
    for i in 0..fig.t_new.len() - k {
        assert!((fig.mean_new[i] - fig.mean_old[i + k]).abs() < 1e-2);
        assert!((fig.t_new[i] - fig.t_old[i + k]).abs() < 1e-12);
    }
    // beyond the old window the band reverts towards the prior
    assert!(fig.std_new.last().unwrap() > fig.std_old.last().unwrap());
}

#[test]
fn bad_input_gives_typed_errors() {
    assert!(matches!(
        "gp-foo".parse::<PriorKind>(),
        Err(ControlError::UnknownPrior { .. })
    ));
    assert!(matches!(
        "pi2".parse::<Method>(),
        Err(ControlError::UnknownMethod { .. })
    ));
    let mut cfg = PlanConfig::new("Pendulum-v1", Method::Lbps, PriorKind::GpSe);
    cfg.prior.lengthscale = 0.0;
    assert!(matches!(
        plan(&cfg),
        Err(ControlError::InvalidConfig {
            field: "prior.lengthscale",
            ..
        })
    ));
    cfg.prior.lengthscale = -1.0;
    assert!(matches!(
        cfg.validate(),
        Err(ControlError::InvalidConfig { .. })
    ));
    let mut cfg = PlanConfig::new("Pendulum-v1", Method::Cem, PriorKind::GpSe);
    cfg.samples = 8;
    assert!(matches!(
        plan(&cfg),
        Err(ControlError::TooFewSamples {
            samples: 8,
            elites: 10
        })
    ));
    let cfg = PlanConfig::new("Pendulum-v9", Method::Mppi, PriorKind::GpSe);
    assert!(matches!(plan(&cfg), Err(ControlError::Env(_))));
    let cfg = PlanConfig::new("CartPole-v1", Method::Mppi, PriorKind::GpSe);
    assert!(matches!(
        plan(&cfg),
        Err(ControlError::UnsupportedActionSpace { .. })
    ));
    let mut cfg = PlanConfig::new("Pendulum-v1", Method::Mppi, PriorKind::GpSe);
    cfg.anneal = Some(1.5);
    assert!(matches!(
        cfg.validate(),
        Err(ControlError::InvalidConfig {
            field: "anneal",
            ..
        })
    ));
    // serde: unknown fields and unknown names are errors too
    let bad: Result<PlanConfig, _> =
        serde_json::from_str(r#"{"method": {"method": "lbps"}, "prior": {"kind": "gp-xx"}}"#);
    assert!(bad.is_err());
    let ok: PlanConfig = serde_json::from_str(
        r#"{"method": {"method": "lbps"}, "prior": {"kind": "gp-matern32", "lengthscale": 0.5}}"#,
    )
    .unwrap();
    assert_eq!(ok.samples, 64);
    assert!(ok.validate().is_ok());
}
