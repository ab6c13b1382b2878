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

/// The SAC presets train (a few hundred steps, small networks), write a run folder, and
/// `eval_run` reloads it to the same evaluation bits (the mode is deterministic); the
/// continuous random baselines likewise.
#[test]
fn sac_and_continuous_random_runs_reload_to_the_same_evaluation() {
    let root = tmpdir("sac");
    for (preset, steps) in [
        ("pendulum-sac", 400u64),
        ("mountaincarcontinuous-sac", 320),
        ("lunarlandercontinuous-sac", 300),
    ] {
        let mut cfg = preset_config(preset).unwrap();
        cfg.set_max_steps(steps);
        cfg.eval_episodes = 2;
        if let gprl_experiments::config::AgentConfig::Sac(s) = &mut cfg.agent {
            s.net_arch = vec![16, 16];
            s.learning_starts = s.learning_starts.min(100);
            s.batch_size = 32;
        }
        let dir = root.join(preset);
        let (summary, _) = train_and_eval(&cfg, Some(&dir), &mut []).unwrap();
        assert_eq!(summary.train_steps, steps, "{preset}");
        let ev = eval_run(&dir, 2).unwrap();
        let want = summary.eval.as_ref().unwrap();
        assert_eq!(
            ev.mean_return.to_bits(),
            want.mean_return.to_bits(),
            "{preset}"
        );
        let updates = std::fs::read_to_string(dir.join("updates.csv")).unwrap();
        assert!(updates.contains("critic_loss"), "{preset} trained");
    }
    for preset in ["pendulum-random", "mountaincarcontinuous-random"] {
        let mut cfg = preset_config(preset).unwrap();
        cfg.episodes = 1;
        cfg.eval_episodes = 1;
        let dir = root.join(preset);
        train_and_eval(&cfg, Some(&dir), &mut []).unwrap();
        assert_eq!(eval_run(&dir, 1).unwrap().episodes, 1);
    }
    std::fs::remove_dir_all(&root).unwrap();
}

fn copy_run(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn bad_checkpoints_and_zero_episodes_are_refused_naming_file_and_field() {
    let root = tmpdir("badck");
    let mut cfg = preset_config("cartpole-random").unwrap();
    cfg.episodes = 2;
    cfg.eval_episodes = 1;
    let r = root.join("r");
    train_and_eval(&cfg, Some(&r), &mut []).unwrap();
    let mut cfg = preset_config("cartpole-dqn-linear").unwrap();
    cfg.episodes = 2;
    cfg.eval_episodes = 1;
    let d = root.join("d");
    train_and_eval(&cfg, Some(&d), &mut []).unwrap();
    // zero episodes
    let err = eval_run(&r, 0).unwrap_err();
    assert_eq!(err.invalid_field(), Some("episodes"), "{err}");
    let refused = |dir: &std::path::Path, want: &str| {
        let err = eval_run(dir, 1).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ExpError::Checkpoint { .. }), "{msg}");
        let file = dir.join("checkpoint.json").display().to_string();
        assert_eq!(msg.matches(&file).count(), 1, "{msg}");
        assert!(msg.contains(want), "{msg}");
    };
    // a DQN checkpoint under a config that trains the random agent, and the reverse
    let x = root.join("dqn_ck_random_cfg");
    copy_run(&r, &x);
    std::fs::copy(d.join("checkpoint.json"), x.join("checkpoint.json")).unwrap();
    refused(&x, "another agent kind");
    let y = root.join("random_ck_dqn_cfg");
    copy_run(&d, &y);
    std::fs::copy(r.join("checkpoint.json"), y.join("checkpoint.json")).unwrap();
    refused(&y, "another agent kind");
    // invalid normalisation statistics
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(r.join("checkpoint.json")).unwrap()).unwrap();
    for (i, (stats, field)) in [
        (
            serde_json::json!({"mean": [0, 0, 0, 0], "var": [1, -1, 1, 1], "count": 5}),
            "obs_stats.var[1]",
        ),
        (
            serde_json::json!({"mean": [0, 0, 0, 0], "var": [1, 1, 1, 1], "count": 0}),
            "obs_stats.count",
        ),
        (
            serde_json::json!({"mean": [0, 0, 0, 0], "var": [1, 1, 1, 1], "count": -3}),
            "obs_stats.count",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let z = root.join(format!("stats{i}"));
        copy_run(&r, &z);
        let mut ck = ck.clone();
        ck["obs_stats"] = stats;
        // (JSON has no infinities: serde_json refuses 1e309 as it parses, so the non-finite
        // checks only guard hand-built values)
        std::fs::write(z.join("checkpoint.json"), ck.to_string()).unwrap();
        refused(&z, field);
    }
    // a truncated checkpoint
    let t = root.join("truncated");
    copy_run(&d, &t);
    let full = std::fs::read_to_string(d.join("checkpoint.json")).unwrap();
    std::fs::write(t.join("checkpoint.json"), &full[..full.len() / 2]).unwrap();
    refused(&t, "truncated");
    // the originals still load
    assert_eq!(eval_run(&r, 1).unwrap().episodes, 1);
    assert_eq!(eval_run(&d, 1).unwrap().episodes, 1);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn stale_temp_folders_of_dead_runs_are_removed_live_ones_kept() {
    let root = tmpdir("stale");
    std::fs::create_dir_all(&root).unwrap();
    // pid 4194305 is above Linux's pid_max: that process cannot exist
    let dead = root.join(".r.tmp-4194305-123");
    let live = root.join(format!(".r.tmp-{}-123", std::process::id()));
    let other = root.join(".other.tmp-4194305-123");
    for d in [&dead, &live, &other] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("episodes.csv"), "x").unwrap();
    }
    let mut cfg = preset_config("cartpole-random").unwrap();
    cfg.episodes = 1;
    cfg.eval_episodes = 0;
    train_and_eval(&cfg, Some(&root.join("r")), &mut []).unwrap();
    assert!(root.join("r").join("checkpoint.json").is_file());
    if std::path::Path::new("/proc/self").is_dir() {
        assert!(!dead.exists(), "a dead run's temp folder is removed");
    }
    assert!(live.exists(), "a live process's temp folder is kept");
    assert!(other.exists(), "another run name's temp folder is kept");
    std::fs::remove_dir_all(&root).unwrap();
}
