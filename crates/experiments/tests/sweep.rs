//! Sweeps (issue 15): plan expansion and run ids, the local backend, resuming, splitting and
//! extending a sweep, and the bad input each refused with its own error.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use gprl_experiments::sweep::{
    check_dir, plan, run_local, run_planned_json, sweep_report, write_manifest, LocalOutcome, Plan,
    RunEnd, RunFiles, Shard, SweepSpec,
};
use gprl_experiments::ExpError;

fn smoke() -> SweepSpec {
    SweepSpec::load("smoke").unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gprl_sweep_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// One invocation of the local backend (manifest checked and written first, as the CLI does).
fn invoke(dir: &Path, p: &Plan, shard: Shard) -> LocalOutcome {
    let m = check_dir(dir, p).unwrap();
    write_manifest(dir, &m).unwrap();
    run_local(dir, p, shard, 2, &|_, _| {}, &AtomicBool::new(false)).unwrap()
}

fn counts(o: &LocalOutcome) -> (usize, usize, usize) {
    (
        o.count(|e| *e == RunEnd::Done),
        o.count(|e| *e == RunEnd::Skipped),
        o.count(|e| matches!(e, RunEnd::Failed { .. })),
    )
}

/// The files of a run folder that do not hold wall times: bit-identical across reruns.
fn deterministic_files(dir: &Path, folder: &str) -> Vec<(String, String)> {
    let d = dir.join("runs").join(folder);
    let mut out = Vec::new();
    for name in ["checkpoint.json", "config.toml", "run.json", "updates.csv"] {
        out.push((
            name.to_string(),
            std::fs::read_to_string(d.join(name)).unwrap(),
        ));
    }
    // episodes.csv without its wall_s column, the evaluation returns of the summary
    let eps = std::fs::read_to_string(d.join("episodes.csv")).unwrap();
    let no_wall: Vec<String> = eps
        .lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(4);
            c.join(",")
        })
        .collect();
    out.push(("episodes.csv".into(), no_wall.join("\n")));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    out.push(("eval.returns".into(), s["eval"]["returns"].to_string()));
    out
}

#[test]
fn plan_ids_are_stable_and_change_with_every_field() {
    let p = plan(&smoke()).unwrap();
    assert_eq!(p.runs.len(), 6);
    assert_eq!(p.variants, ["cartpole-random", "cartpole-dqn-mlp"]);
    assert_eq!(
        p.runs.iter().map(|r| r.seed).collect::<Vec<_>>(),
        [0, 1, 2, 0, 1, 2]
    );
    // overrides applied: the sweep-wide budget and the DQN's own settings
    assert_eq!(p.runs[0].config.episodes, 100);
    assert_eq!(p.runs[3].config.max_steps, Some(4000));
    let ids: std::collections::BTreeSet<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids.len(), 6);
    // stable: the same plan twice (the hash of canonical JSON is platform-independent: its
    // pieces are pinned in the unit tests of sweep::plan)
    assert_eq!(plan(&smoke()).unwrap(), p);
    let pinned = &p.runs[0];
    assert_eq!(pinned.folder, format!("cartpole-random-s0-{}", pinned.id));
    // a change of any field changes the id
    let base = p.runs[3].config.clone();
    let id =
        |c: &gprl_experiments::config::RunConfig| gprl_experiments::sweep::plan::run_id(c).unwrap();
    assert_eq!(id(&base), p.runs[3].id);
    let mut c = base.clone();
    c.seed = 7;
    assert_ne!(id(&c), id(&base));
    let mut c = base.clone();
    c.eval_episodes += 1;
    assert_ne!(id(&c), id(&base));
    let mut c = base.clone();
    if let gprl_experiments::config::AgentConfig::Dqn(d) = &mut c.agent {
        d.learning_rate *= 1.0 + 1e-12;
    }
    assert_ne!(id(&c), id(&base));
    // a grid and a random search expand as their product, the draws keep when samples grow
    let text = include_str!("../configs/sweeps/smoke.toml").replace(
        "[report]",
        "[preset.\"cartpole-dqn-mlp\".grid]\n\"agent.gamma\" = [0.9, 0.99]\n\n[report]",
    );
    let g = plan(&SweepSpec::from_toml(&text).unwrap()).unwrap();
    assert_eq!(g.runs.len(), 3 + 2 * 3);
    assert_eq!(g.variants.len(), 3);
    assert!(g
        .variants
        .contains(&"cartpole-dqn-mlp[agent.gamma=0.9]".to_string()));
    let random = |n: u64| {
        let t = text.replace(
            "seeds = 3",
            &format!("seeds = 3\nsamples = {n}\nsampler_seed = 4"),
        );
        let t = t.replace(
            "[report]",
            "[preset.\"cartpole-dqn-mlp\".random]\n\"agent.learning_rate\" = { log_uniform = [1e-4, 1e-2] }\n\"agent.batch_size\" = { int = [16, 64] }\n\n[report]",
        );
        plan(&SweepSpec::from_toml(&t).unwrap()).unwrap()
    };
    let (r2, r4) = (random(2), random(4));
    assert_eq!(r2.runs.len(), 3 + 2 * 2 * 3);
    assert_eq!(r4.runs.len(), 3 + 2 * 4 * 3);
    for r in &r2.runs {
        assert!(r4.runs.iter().any(|x| x.id == r.id), "{}", r.variant);
        if let gprl_experiments::config::AgentConfig::Dqn(d) = &r.config.agent {
            assert!((1e-4..=1e-2).contains(&d.learning_rate) && (16..=64).contains(&d.batch_size));
        }
    }
}

#[test]
fn a_failing_run_is_reported_and_does_not_stop_the_sweep() {
    // SAC cannot act on CartPole's discrete actions: the run fails when it starts.
    let text = "name = \"fail\"\npresets = [\"cartpole-random\", \"pendulum-sac\"]\nseeds = 2\n\
                [set]\nepisodes = 5\neval_episodes = 2\n\
                [preset.\"pendulum-sac\".set]\nenv = \"CartPole-v1\"\n";
    let p = plan(&SweepSpec::from_toml(text).unwrap()).unwrap();
    let dir = tmp("fail");
    let o = invoke(&dir, &p, Shard::default());
    assert_eq!(counts(&o), (2, 0, 2), "{o:?}");
    for (_, e) in &o.ends[2..] {
        assert!(
            matches!(e, RunEnd::Failed { error } if !error.is_empty()),
            "{e:?}"
        );
    }
    assert!(!dir.join("runs").join(&p.runs[2].folder).exists());
    // the report covers the finished runs; the next invocation retries the failed ones only
    let (report, _) = sweep_report(&dir, &p, None).unwrap().unwrap();
    assert_eq!(report.runs.len(), 2);
    assert_eq!(counts(&invoke(&dir, &p, Shard::default())), (0, 2, 2));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_sweeps_are_refused_with_one_clear_error() {
    let smoke = include_str!("../configs/sweeps/smoke.toml");
    // an unknown config path, at the top level, in the agent table, past a value
    for (path, want) in [
        ("episode", "no such field"),
        ("agent.learnin_rate", "no such field"),
        ("episodes.x", "not a table"),
        ("normalize.clip", "not set in the preset"),
        ("seed", "may not be set"),
    ] {
        let t = smoke.replace(
            "[report]",
            &format!("[preset.\"cartpole-dqn-mlp\".grid]\n\"{path}\" = [1]\n\n[report]"),
        );
        let e = plan(&SweepSpec::from_toml(&t).unwrap()).unwrap_err();
        match &e {
            ExpError::UnknownConfigPath {
                path: p,
                preset,
                why,
            } => {
                assert_eq!(p, path);
                assert_eq!(preset, "cartpole-dqn-mlp");
                assert!(why.contains(want), "{path}: {e}");
            }
            _ => panic!("{path}: {e}"),
        }
    }
    // a DQN field set for the random agent too
    let t = smoke.replace("episodes = 100", "episodes = 100\n\"agent.gamma\" = 0.9");
    let e = plan(&SweepSpec::from_toml(&t).unwrap()).unwrap_err();
    assert!(
        matches!(&e, ExpError::UnknownConfigPath { preset, .. } if preset == "cartpole-random"),
        "{e}"
    );
    // an out-of-range value names the field
    let t = smoke.replace("episodes = 100", "episodes = 0");
    let e = plan(&SweepSpec::from_toml(&t).unwrap()).unwrap_err();
    assert_eq!(e.invalid_field(), Some("episodes"), "{e}");
    // an empty grid
    let t = smoke.replace("[report]", "[grid]\neval_episodes = []\n\n[report]");
    let e = SweepSpec::from_toml(&t).unwrap_err();
    assert!(matches!(e, ExpError::EmptySweep(_)), "{e}");
    // an unparsable file, an unknown preset
    assert!(matches!(
        SweepSpec::from_toml(&smoke.replace("seeds = 3", "seeds = [")),
        Err(ExpError::SweepParse(_))
    ));
    let t = smoke.replace("\"cartpole-random\",", "\"cartpole-randm\",");
    assert!(matches!(
        plan(&SweepSpec::from_toml(&t).unwrap()),
        Err(ExpError::UnknownPreset { .. }) | Err(ExpError::SweepParse(_))
    ));
}

#[test]
fn a_local_sweep_resumes_splits_and_extends_with_identical_results() {
    let p = plan(&smoke()).unwrap();
    // whole sweep in one go
    let full = tmp("full");
    let o = invoke(&full, &p, Shard::default());
    assert_eq!(counts(&o), (6, 0, 0), "{o:?}");
    let (report, best) = sweep_report(&full, &p, None).unwrap().unwrap();
    assert_eq!(report.rows.len(), 2);
    assert_eq!(report.runs.len(), 6);
    assert!(
        report.rows[1].p_value.is_some(),
        "DQN is tested against random"
    );
    assert!(best.is_some());
    // again: everything skipped
    let o = invoke(&full, &p, Shard::default());
    assert_eq!(counts(&o), (0, 6, 0));
    // one summary deleted: exactly that run reruns, bit-identical
    let victim = &p.runs[4];
    let before = deterministic_files(&full, &victim.folder);
    std::fs::remove_file(full.join("runs").join(&victim.folder).join("summary.json")).unwrap();
    let o = invoke(&full, &p, Shard::default());
    assert_eq!(counts(&o), (1, 5, 0));
    assert_eq!(o.ends[4], (victim.id.clone(), RunEnd::Done));
    assert_eq!(deterministic_files(&full, &victim.folder), before);
    // split in two shards (one thread, another order): the same results
    let split = tmp("split");
    let a = invoke(&split, &p, Shard { index: 0, count: 2 });
    let b = invoke(&split, &p, Shard { index: 1, count: 2 });
    assert_eq!(counts(&a).0 + counts(&b).0, 6);
    assert!(a.count(|e| *e == RunEnd::OtherShard) > 0);
    for r in &p.runs {
        assert_eq!(
            deterministic_files(&split, &r.folder),
            deterministic_files(&full, &r.folder),
            "{}",
            r.folder
        );
    }
    // the worker's entry point gives the same files from the serialised run
    let files: RunFiles = serde_json::from_str(
        &run_planned_json(&serde_json::to_string(&p.runs[3]).unwrap()).unwrap(),
    )
    .unwrap();
    let d = full.join("runs").join(&p.runs[3].folder);
    assert_eq!(
        files.files["checkpoint.json"],
        std::fs::read_to_string(d.join("checkpoint.json")).unwrap()
    );
    // extending the grid (one more seed) reuses the six finished runs
    let t = include_str!("../configs/sweeps/smoke.toml").replace("seeds = 3", "seeds = 4");
    let p4 = plan(&SweepSpec::from_toml(&t).unwrap()).unwrap();
    let o = invoke(&full, &p4, Shard::default());
    assert_eq!(counts(&o), (2, 6, 0));
    // shrinking it back (the file changed: runs it planned are gone) is refused, nothing lost
    let t =
        include_str!("../configs/sweeps/smoke.toml").replace("episodes = 100", "episodes = 101");
    let changed = plan(&SweepSpec::from_toml(&t).unwrap()).unwrap();
    let e = check_dir(&full, &changed).unwrap_err();
    assert!(
        matches!(&e, ExpError::SweepDir { why, .. } if why.contains("sweep file changed")),
        "{e}"
    );
    // another sweep's folder is refused
    let mut other = smoke();
    other.name = "other".into();
    let e = check_dir(&full, &plan(&other).unwrap()).unwrap_err();
    assert!(
        matches!(&e, ExpError::SweepDir { why, .. } if why.contains("belongs to sweep 'smoke'")),
        "{e}"
    );
    // a non-empty folder that is no sweep's
    let stray = tmp("stray");
    std::fs::create_dir_all(&stray).unwrap();
    std::fs::write(stray.join("x"), "x").unwrap();
    assert!(matches!(
        check_dir(&stray, &p),
        Err(ExpError::SweepDir { .. })
    ));
    let o = invoke(&full, &p4, Shard::default());
    assert_eq!(counts(&o), (0, 8, 0), "nothing finished was lost");
    for d in [full, split, stray] {
        let _ = std::fs::remove_dir_all(d);
    }
}
