//! Run directories: atomic write, refusal to overwrite, eval of a saved run, bad run folders.

use gprl_experiments::presets::preset_config;
use gprl_experiments::results::{eval_run, read_summary, train_and_eval};
use gprl_experiments::ExpError;

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gprl-rl-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn train_writes_a_run_that_eval_reloads_and_never_overwrites() {
    let root = tmpdir("runs");
    let dir = root.join("chain");
    let mut cfg = preset_config("chain-gpq-exact").unwrap();
    cfg.episodes = 15;
    let (summary, _) = train_and_eval(&cfg, Some(&dir), &mut []).unwrap();
    for f in [
        "config.toml",
        "episodes.csv",
        "updates.csv",
        "summary.json",
        "checkpoint.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + summary.train_episodes);
    let back = read_summary(&dir).unwrap();
    assert_eq!(
        (back.train_episodes, back.train_steps, &back.agent),
        (summary.train_episodes, summary.train_steps, &summary.agent)
    );
    assert!((back.train_mean_return - summary.train_mean_return).abs() < 1e-12);
    // the reloaded agent evaluates like the trained one did (same eval seed, same state)
    let ev = eval_run(&dir, cfg.eval_episodes).unwrap();
    assert_eq!(ev.episodes, cfg.eval_episodes);
    assert!((ev.mean_return - summary.eval.as_ref().unwrap().mean_return).abs() < 0.5);
    // a second run into the same folder is refused and leaves the first intact
    let before = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let err = train_and_eval(&cfg, Some(&dir), &mut []).unwrap_err();
    assert!(matches!(err, ExpError::RunDir { .. }), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("summary.json")).unwrap(),
        before
    );
    // an empty existing folder is fine
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    train_and_eval(&cfg, Some(&empty), &mut []).unwrap();
    assert!(empty.join("summary.json").is_file());
    // no temporary folders left behind
    let leftovers: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
    // not a run
    assert!(matches!(eval_run(&root, 3), Err(ExpError::RunDir { .. })));
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn dqn_and_random_checkpoints_round_trip() {
    let root = tmpdir("dqn");
    let mut cfg = preset_config("cartpole-dqn-linear").unwrap();
    cfg.episodes = 5;
    cfg.eval_episodes = 3;
    if let gprl_experiments::config::AgentConfig::Dqn(d) = &mut cfg.agent {
        d.learning_starts = 10;
        d.train_freq = 16;
        d.gradient_steps = 4;
    }
    let (summary, _) = train_and_eval(&cfg, Some(&root.join("d")), &mut []).unwrap();
    let ev = eval_run(&root.join("d"), 3).unwrap();
    assert_eq!(ev.returns.len(), 3);
    assert!(summary.train_steps > 0);
    let mut cfg = preset_config("cartpole-random").unwrap();
    cfg.episodes = 3;
    cfg.eval_episodes = 2;
    train_and_eval(&cfg, Some(&root.join("r")), &mut []).unwrap();
    assert_eq!(eval_run(&root.join("r"), 2).unwrap().episodes, 2);
    std::fs::remove_dir_all(&root).unwrap();
}
