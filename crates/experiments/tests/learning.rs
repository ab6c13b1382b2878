//! Learning tests that go through presets and run files: the registry builds the agent, the
//! runner trains it, and the run's checks and evaluation behave as documented.

use gprl_experiments::presets::preset_config;
use gprl_experiments::results::{train, train_and_eval};
use gprl_rl::runner::{evaluate, RunEnv};

#[test]
fn gpq_svgp_refit_reaches_a_modest_cartpole_threshold() {
    // The cartpole-gpq-svgp-refit preset (SVGP M = 128, refit targets, Thompson sampling) with a
    // test-sized budget: seed 6 passes a 10-episode solve check after ~1.3k steps in
    // `gprl compare`; here the same solve check (stop when solved) within 4k steps at most, then
    // 10 greedy evaluation episodes.
    let mut cfg = preset_config("cartpole-gpq-svgp-refit").unwrap();
    cfg.seed = 6;
    cfg.max_steps = Some(4_000);
    cfg.eval_episodes = 10;
    cfg.solve_check = Some(gprl_rl::config::SolveCheck {
        every_episodes: 5,
        episodes: 10,
        threshold: 475.0,
        stop_when_solved: true,
        keep_best: false,
        keep_checking: false,
    });
    // The runner's evaluation: the training env's observation normaliser, frozen.
    let (summary, _) = train_and_eval(&cfg, None, &mut []).unwrap();
    assert!(
        summary.time_to_solve_s.is_some(),
        "the solve check never passed"
    );
    let ev = summary.eval.expect("evaluation ran");
    // random: ~22.
    assert!(ev.mean_return > 300.0, "eval mean {}", ev.mean_return);
}

#[test]
fn keep_best_returns_the_policy_of_the_best_check() {
    // DQN on CartPole with checks every 3 episodes for 5k steps: the check means vary, and with
    // keep_best the returned agent must be the best check's policy, i.e. replaying that check
    // (same evaluation seed, greedy DQN: deterministic) must give its mean again.
    let mut cfg = preset_config("cartpole-dqn-mlp").unwrap();
    cfg.seed = 2;
    cfg.max_steps = Some(5_000);
    cfg.solve_check = Some(gprl_rl::config::SolveCheck {
        every_episodes: 3,
        episodes: 3,
        threshold: 1e9,
        stop_when_solved: false,
        keep_best: true,
        keep_checking: false,
    });
    let mut out = train(&cfg, &mut []).unwrap();
    assert!(out.kept_best);
    let best = out.best_check.clone().expect("checks ran");
    let means: Vec<f64> = out.checks.iter().map(|c| c.mean_return).collect();
    let max = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(best.mean_return, max, "{means:?}");
    // The best check is not the last one, so a run that returned its last policy would differ.
    let last = out.checks.last().unwrap();
    assert!(last.mean_return < best.mean_return, "{means:?}");
    let mut env = RunEnv::new(&cfg.train_config()).unwrap();
    env.set_stats(out.obs_stats.clone()).unwrap();
    let seed = gprl_rl::runner::derive_seed(cfg.seed, "solve") ^ best.episode;
    let again = evaluate(out.agent.as_mut(), &mut env, 3, seed).unwrap();
    assert_eq!(again.mean_return, best.mean_return, "{means:?}");
    // Without keep_best the same run returns its last policy.
    cfg.solve_check.as_mut().unwrap().keep_best = false;
    let mut plain = train(&cfg, &mut []).unwrap();
    assert!(!plain.kept_best);
    // keep_best only snapshots: the training itself is the same.
    let key = |c: &gprl_rl::runner::CheckRecord| (c.episode, c.steps, c.mean_return);
    assert_eq!(
        plain.checks.iter().map(key).collect::<Vec<_>>(),
        out.checks.iter().map(key).collect::<Vec<_>>()
    );
    let again = evaluate(plain.agent.as_mut(), &mut env, 3, seed).unwrap();
    assert_ne!(again.mean_return, best.mean_return, "{means:?}");
}
