//! The Optuna search's Rust side (issue 15 item 4; docs/design/sweeps.md, "The Optuna search"):
//! the `[search]` table and its refusals, trial points planned exactly as a sweep plans its
//! runs, and the solve-check hook that lets a pruner stop a run after a check.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::atomic::AtomicBool;

use gprl_experiments::sweep::{
    plan, plan_trials, run_planned, run_planned_checked, search_space, SweepSpec,
};
use serde_json::{json, Value};

fn smoke() -> SweepSpec {
    SweepSpec::load("smoke-optuna").unwrap()
}

fn point(lr: f64, batch: i64) -> BTreeMap<String, Value> {
    BTreeMap::from([
        ("agent.learning_rate".to_string(), json!(lr)),
        ("agent.batch_size".to_string(), json!(batch)),
    ])
}

#[test]
fn the_search_space_is_checked_against_the_preset_and_planning_is_refused() {
    let spec = smoke();
    let e = plan(&spec).unwrap_err().to_string();
    assert!(
        e.contains("Optuna search") && e.contains("--backend ray"),
        "{e}"
    );
    let s = search_space(&spec).unwrap();
    assert_eq!(s.preset, "cartpole-dqn-mlp");
    assert_eq!(s.seeds, vec![0, 1]);
    assert_eq!(s.axes.len(), 2);
    assert_eq!(s.search.trials, 4);
    assert_eq!(s.search.pruner.min_resource, 1000);
    // The built-in LunarLander search is valid too.
    let l = search_space(&SweepSpec::load("lunarlander-dqn-optuna").unwrap()).unwrap();
    assert_eq!((l.search.trials, l.seeds.len(), l.axes.len()), (40, 2, 7));
    // A planned sweep has no search space.
    let e = search_space(&SweepSpec::load("smoke").unwrap()).unwrap_err();
    assert!(e.to_string().contains("no [search]"), "{e}");
    // An axis the preset's config does not have is refused when the space is built.
    let bad = include_str!("../configs/sweeps/smoke-optuna.toml")
        .replace("\"agent.batch_size\"", "\"agent.batchsize\"");
    let e = search_space(&SweepSpec::from_toml(&bad).unwrap()).unwrap_err();
    assert!(e.to_string().contains("agent.batchsize"), "{e}");
}

#[test]
fn bad_search_tables_are_refused_with_one_clear_error() {
    let base = include_str!("../configs/sweeps/smoke-optuna.toml");
    let cases: &[(&str, &str, &str)] = &[
        (
            "presets = [\"cartpole-dqn-mlp\"]",
            "presets = [\"cartpole-dqn-mlp\", \"cartpole-random\"]",
            "one preset",
        ),
        (
            "[search]\n",
            "[grid]\n\"agent.gamma\" = [0.9]\n[search]\n",
            "[grid]",
        ),
        ("[search]\n", "samples = 3\n[search]\n", "samples"),
        ("trials = 4", "trials = 0", "trials = 0"),
        ("trials = 4", "trials = 4\nsampler = \"random\"", "tpe"),
        (
            "reduction_factor = 2",
            "reduction_factor = 1",
            "reduction_factor",
        ),
        (
            "kind = \"successive-halving\"",
            "kind = \"hyperband\"",
            "hyperband",
        ),
        ("min_resource = 1000", "min_resource = 0", "min_resource"),
        ("concurrency = 2", "concurrency = 0", "concurrency"),
        ("trials = 4", "trials = 4\nbogus = 1", "bogus"),
        (
            "[search]\n",
            "[report]\nmetric = \"steps_to_solve\"\n[search]\n",
            "eval_mean or train_mean",
        ),
    ];
    for (from, to, want) in cases {
        assert!(base.contains(from), "{from}");
        let e = SweepSpec::from_toml(&base.replacen(from, to, 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{to}: {e}");
    }
    let no_random = base
        .replace(
            "\"agent.learning_rate\" = { log_uniform = [1e-4, 1e-2] }\n",
            "",
        )
        .replace("\"agent.batch_size\" = { choice = [32, 64] }\n", "");
    let e = SweepSpec::from_toml(&no_random).unwrap_err().to_string();
    assert!(e.contains("[random]"), "{e}");
}

#[test]
fn a_trial_is_planned_exactly_as_a_sweep_with_the_same_values() {
    let spec = smoke();
    let p = plan_trials(&spec, &[point(3e-3, 32), point(1e-4, 64)]).unwrap();
    assert_eq!(p.runs.len(), 4);
    assert_eq!(p.variants.len(), 2);
    assert_eq!(p.runs[0].seed, 0);
    assert_eq!(p.runs[1].seed, 1);
    // The same values as a planned sweep's [set]: the same configs, so the same run ids.
    let planned = include_str!("../configs/sweeps/smoke-optuna.toml");
    let cut = planned.find("[random]").unwrap();
    let as_sweep = format!(
        "{}\"agent.learning_rate\" = 3e-3\n\"agent.batch_size\" = 32\n",
        &planned[..cut]
    );
    let q = plan(&SweepSpec::from_toml(&as_sweep).unwrap()).unwrap();
    assert_eq!(q.runs.len(), 2);
    assert_eq!(
        (&q.runs[0].id, &q.runs[1].id),
        (&p.runs[0].id, &p.runs[1].id)
    );
    // Points outside the space are refused.
    let bad: Vec<(BTreeMap<String, Value>, &str)> = vec![
        (point(1.0, 32), "outside"),
        (point(3e-3, 48), "outside"),
        (
            BTreeMap::from([("agent.learning_rate".to_string(), json!(1e-3))]),
            "has no value",
        ),
        (
            {
                let mut m = point(1e-3, 32);
                m.insert("agent.gamma".into(), json!(0.9));
                m
            },
            "not an axis",
        ),
    ];
    for (pt, want) in bad {
        let e = plan_trials(&spec, &[pt]).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
    let e = plan_trials(&SweepSpec::load("smoke").unwrap(), &[]).unwrap_err();
    assert!(e.to_string().contains("no [search]"), "{e}");
}

#[test]
fn a_check_hook_sees_every_check_and_can_stop_a_run_after_one() {
    let spec = smoke();
    let p = plan_trials(&spec, &[point(3e-3, 32)]).unwrap();
    let run = &p.runs[0];
    let stop = AtomicBool::new(false);
    let plain = run_planned(run, &stop).unwrap().unwrap();
    // A hook that always continues changes nothing and sees every check of the run.
    let mut seen = Vec::new();
    let hooked = run_planned_checked(run, &stop, &mut |c| {
        seen.push((c.steps, c.mean_return));
        ControlFlow::Continue(())
    })
    .unwrap()
    .unwrap();
    for f in ["checkpoint.json", "updates.csv"] {
        assert_eq!(plain.files[f], hooked.files[f], "{f}");
    }
    let no_wall = |t: &str| -> Vec<String> {
        t.lines()
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                format!("{},{},{}", c[0], c[1], c[3])
            })
            .collect()
    };
    assert_eq!(
        no_wall(&plain.files["checks.csv"]),
        no_wall(&hooked.files["checks.csv"])
    );
    assert!(!hooked.files.contains_key("pruned.json"));
    let rows = plain.files["checks.csv"].lines().count() - 1;
    assert!(rows >= 3, "{rows} checks");
    assert_eq!(seen.len(), rows);
    // Break at the second check: training ends there, the run is still evaluated and returned.
    let mut n = 0;
    let cut = run_planned_checked(run, &stop, &mut |_| {
        n += 1;
        if n == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap()
    .unwrap();
    assert_eq!(n, 2);
    assert_eq!(cut.files["checks.csv"].lines().count() - 1, 2);
    let pruned: Value = serde_json::from_str(&cut.files["pruned.json"]).unwrap();
    assert_eq!(pruned["steps"].as_u64(), Some(seen[1].0));
    let summary: Value = serde_json::from_str(&cut.files["summary.json"]).unwrap();
    assert!(summary["eval"]["returns"]
        .as_array()
        .is_some_and(|r| r.len() == 5));
    let result: Value = serde_json::from_str(&cut.files["result.json"]).unwrap();
    assert_eq!(result["train_steps"].as_u64(), Some(seen[1].0));
}
