//! `gprl sweep` end to end: the smoke sweep on the local backend, resumed, split and extended,
//! and the bad input of issue 15 — each one `error: ` line, exit 1, nothing finished lost.

use std::path::{Path, PathBuf};
use std::process::Command;

fn gprl_env(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gprl"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("run gprl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn gprl(args: &[&str]) -> (i32, String, String) {
    gprl_env(args, &[])
}

fn last_json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("a JSON summary")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gprl_cli_sweep_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

const SMOKE: &str = include_str!("../../experiments/configs/sweeps/smoke.toml");

/// Run the sweep `file` into `dir` with `extra` flags; the JSON summary.
fn sweep_run(file: &str, dir: &Path, extra: &[&str]) -> serde_json::Value {
    let d = s(dir);
    let mut args = vec!["sweep", "run", file, "--out", &d, "--json", "-q"];
    args.extend_from_slice(extra);
    let (code, out, err) = gprl(&args);
    assert_eq!(code, 0, "{args:?}: {err}");
    last_json(&out)
}

fn counts(v: &serde_json::Value) -> (u64, u64, u64) {
    (
        v["runs_done"].as_u64().unwrap(),
        v["runs_skipped"].as_u64().unwrap(),
        v["runs_failed"].as_u64().unwrap(),
    )
}

fn run_folders(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    v.sort();
    v
}

fn checkpoint(run: &Path) -> String {
    std::fs::read_to_string(run.join("checkpoint.json")).unwrap()
}

/// `args` fail with exit status 1 and exactly one error line, the last, containing `want`.
fn refused_env(args: &[&str], env: &[(&str, &str)], want: &str) {
    let (code, out, err) = gprl_env(args, env);
    assert_eq!(code, 1, "{args:?}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: {err:?}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains(want),
        "{args:?}: wanted '{want}' in {err}"
    );
    if args.contains(&"--json") {
        assert!(last_json(&out)["error"].as_str().unwrap().contains(want));
    }
}

fn refused(args: &[&str], want: &str) {
    refused_env(args, &[], want)
}

#[test]
fn plan_lists_the_runs_with_their_ids() {
    let (code, out, err) = gprl(&["sweep", "plan", "smoke", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6);
    assert_eq!(v["variants"].as_array().unwrap().len(), 2);
    let ids: std::collections::BTreeSet<&str> =
        runs.iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(ids.len(), 6);
    assert!(ids.iter().all(|i| i.len() == 16));
    // the same ids from the same file on disk
    let f = tmp("smoke.toml");
    std::fs::write(&f, SMOKE).unwrap();
    let (_, out2, _) = gprl(&["sweep", "plan", &s(&f), "--json"]);
    assert_eq!(last_json(&out2)["runs"], v["runs"]);
}

#[test]
fn the_smoke_sweep_runs_resumes_splits_and_extends() {
    let dir = tmp("smoke");
    let v = sweep_run("smoke", &dir, &[]);
    assert_eq!(counts(&v), (6, 0, 0), "{v}");
    for f in [
        "report.json",
        "tables.md",
        "reward_curves.png",
        "reward_curves.svg",
    ] {
        assert!(dir.join("report").join(f).is_file(), "{f}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report/report.json")).unwrap())
            .unwrap();
    assert_eq!(report["rows"].as_array().unwrap().len(), 2);
    assert!(v["best"]["variant"].is_string());
    let runs = run_folders(&dir);
    assert_eq!(runs.len(), 6);
    // each run folder is an ordinary one: gprl eval reads it
    let (code, _, err) = gprl(&["eval", "--run", &s(&runs[0]), "--episodes", "2", "-q"]);
    assert_eq!(code, 0, "{err}");
    // a second invocation skips every run
    let v = sweep_run("smoke", &dir, &[]);
    assert_eq!(counts(&v), (0, 6, 0));
    // a deleted summary reruns exactly that run, to the same bits
    let before = checkpoint(&runs[2]);
    std::fs::remove_file(runs[2].join("summary.json")).unwrap();
    let v = sweep_run("smoke", &dir, &[]);
    assert_eq!(counts(&v), (1, 5, 0));
    assert_eq!(checkpoint(&runs[2]), before);
    assert!(runs[2].join("summary.json").is_file());
    // split in two shards on one thread each: the same runs, the same bits
    let split = tmp("split");
    let a = sweep_run("smoke", &split, &["--shard", "1/2", "--threads", "1"]);
    let b = sweep_run("smoke", &split, &["--shard", "2/2", "--threads", "1"]);
    assert_eq!(counts(&a).0 + counts(&b).0, 6);
    assert_eq!(
        a["runs_other_shards"].as_u64().unwrap(),
        6 - counts(&a).0,
        "{a}"
    );
    let again = run_folders(&split);
    assert_eq!(again.len(), 6);
    for (x, y) in runs.iter().zip(&again) {
        assert_eq!(x.file_name(), y.file_name());
        assert_eq!(checkpoint(x), checkpoint(y), "{}", x.display());
    }
    // extending the grid reuses the finished runs
    let f = tmp("smoke-4.toml");
    std::fs::write(&f, SMOKE.replace("seeds = 3", "seeds = 4")).unwrap();
    let v = sweep_run(&s(&f), &dir, &[]);
    assert_eq!(counts(&v), (2, 6, 0));
    assert_eq!(run_folders(&dir).len(), 8);
}

#[test]
fn bad_sweeps_are_one_clear_error_and_lose_nothing() {
    let dir = tmp("bad");
    let f = tmp("base.toml");
    let one = SMOKE.replace("seeds = 3", "seeds = 1");
    std::fs::write(&f, &one).unwrap();
    let v = sweep_run(&s(&f), &dir, &[]);
    assert_eq!(counts(&v), (2, 0, 0));
    let d = s(&dir);
    let write = |name: &str, text: &str| {
        let p = tmp(name);
        std::fs::write(&p, text).unwrap();
        s(&p)
    };
    // an unknown config path
    let unknown = write(
        "unknown.toml",
        &one.replace(
            "[report]",
            "[preset.\"cartpole-dqn-mlp\".grid]\n\"agent.learnin_rate\" = [1e-3]\n\n[report]",
        ),
    );
    refused(
        &["sweep", "run", &unknown, "--out", &d, "--json"],
        "unknown config path `agent.learnin_rate` for preset cartpole-dqn-mlp",
    );
    refused(&["sweep", "plan", &unknown], "agent.learnin_rate");
    // an empty grid
    let empty = write(
        "empty.toml",
        &one.replace("[report]", "[grid]\neval_episodes = []\n\n[report]"),
    );
    refused(&["sweep", "run", &empty, "--out", &d], "empty grid axis");
    // a file that no longer parses
    let broken = write("broken.toml", &one.replace("seeds = 1", "seeds = [1,"));
    refused(&["sweep", "run", &broken, "--out", &d], "sweep file");
    // the file changed between runs: its finished runs would be orphaned
    let changed = write(
        "changed.toml",
        &one.replace("eval_episodes = 5", "eval_episodes = 6"),
    );
    refused(
        &["sweep", "run", &changed, "--out", &d],
        "the sweep file changed since this folder was written",
    );
    // another sweep in the same folder
    let other = write(
        "other.toml",
        &one.replace("name = \"smoke\"", "name = \"other\""),
    );
    refused(
        &["sweep", "run", &other, "--out", &d],
        "belongs to sweep 'smoke', not 'other'",
    );
    // a folder that is not a sweep's
    let stray = tmp("stray");
    std::fs::create_dir_all(&stray).unwrap();
    std::fs::write(stray.join("notes.txt"), "mine").unwrap();
    refused(
        &["sweep", "run", &s(&f), "--out", &s(&stray)],
        "not a sweep folder",
    );
    assert_eq!(
        std::fs::read_to_string(stray.join("notes.txt")).unwrap(),
        "mine"
    );
    // the Ray backend without the Python package (an interpreter that has no gprl module)
    let no_python = "/nonexistent/python3";
    refused_env(
        &[
            "sweep",
            "run",
            &s(&f),
            "--out",
            &d,
            "--backend",
            "ray",
            "--json",
        ],
        &[("GPRL_PYTHON", no_python)],
        "--backend ray needs the gprl Python package",
    );
    if Command::new("python3")
        .arg("-c")
        .arg("import gprl.sweep")
        .output()
        .is_ok_and(|o| !o.status.success())
    {
        refused_env(
            &["sweep", "run", &s(&f), "--out", &d, "--backend", "ray"],
            &[("GPRL_PYTHON", "python3")],
            "pip install .",
        );
    }
    // flags of the other backend, a bad shard
    refused(
        &["sweep", "run", &s(&f), "--out", &d, "--address", "auto"],
        "--address applies to --backend ray only",
    );
    refused(
        &["sweep", "run", &s(&f), "--out", &d, "--shard", "3/2"],
        "--shard 3/2",
    );
    refused(
        &["sweep", "run", &s(&f), "--out", &d, "--threads", "0"],
        "--threads must be at least 1",
    );
    // nothing finished was lost
    let v = sweep_run(&s(&f), &dir, &[]);
    assert_eq!(counts(&v), (0, 2, 0));
}

/// A stand-in for the Python package's driver (`python -m gprl.sweep`), to check the CLI's side
/// of the hand-off contract of docs/design/sweeps.md: it reads the plan file and, by
/// `FAKE_MODE`, publishes each planned run's folder from a finished local sweep (`copy`, as the
/// real driver publishes what a task returned), reports every run failed (`fail`), or stops
/// with a fatal error (`error`).
const FAKE_DRIVER: &str = r#"
import json, os, shutil, sys


def main():
    args = sys.argv[1:]
    assert args[0] == "run", args
    plan = json.load(open(args[args.index("--plan") + 1]))
    assert plan["format"] == 1 and plan["num_cpus_per_task"] == 1
    mode = os.environ["FAKE_MODE"]
    if mode == "error":
        print(json.dumps({"event": "error", "error": "cannot reach the cluster at nowhere:1"}))
        sys.exit(1)
    done = failed = 0
    for run in plan["runs"]:
        if mode == "copy":
            src = os.path.join(os.environ["FAKE_SOURCE"], "runs", run["folder"])
            tmp = os.path.join(plan["runs_dir"], "." + run["folder"] + ".tmp-1-1")
            shutil.copytree(src, tmp)
            os.rename(tmp, os.path.join(plan["runs_dir"], run["folder"]))
            print(json.dumps({"event": "run_done", "id": run["id"]}))
            done += 1
        else:
            print("not an event line")
            print(json.dumps({"event": "run_failed", "id": run["id"], "error": "worker said no"}))
            failed += 1
    print(json.dumps({"event": "end", "runs_done": done, "runs_failed": failed, "interrupted": False}))


if __name__ == "__main__":
    main()
"#;

#[test]
fn the_ray_hand_off_follows_its_contract() {
    if !Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        eprintln!("skipped: no python3");
        return;
    }
    let pkg = tmp("fakepkg");
    std::fs::create_dir_all(pkg.join("gprl")).unwrap();
    std::fs::write(pkg.join("gprl/__init__.py"), "").unwrap();
    std::fs::write(pkg.join("gprl/sweep.py"), FAKE_DRIVER).unwrap();
    let local = tmp("ray-source");
    assert_eq!(counts(&sweep_run("smoke", &local, &[])), (6, 0, 0));
    let dir = tmp("ray");
    let d = s(&dir);
    let run = |mode: &str| {
        gprl_env(
            &[
                "sweep",
                "run",
                "smoke",
                "--backend",
                "ray",
                "--out",
                &d,
                "--json",
                "-q",
            ],
            &[
                ("GPRL_PYTHON", "python3"),
                ("PYTHONPATH", &s(&pkg)),
                ("FAKE_MODE", mode),
                ("FAKE_SOURCE", &s(&local)),
            ],
        )
    };
    // a fatal driver error is one error line, nothing finished lost
    let (code, out, err) = run("error");
    assert_eq!(code, 1, "{err}");
    assert!(
        last_json(&out)["error"]
            .as_str()
            .unwrap()
            .contains("the Ray driver stopped: cannot reach the cluster at nowhere:1"),
        "{out}"
    );
    // failed runs are counted with their errors
    let (code, out, err) = run("fail");
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(counts(&v), (0, 0, 6), "{v}");
    assert_eq!(v["failed"][0]["error"], "worker said no");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ray-plan.json")).unwrap()).unwrap();
    assert_eq!(plan["runs"].as_array().unwrap().len(), 6);
    // runs published by the driver count as done, the report is the local backend's
    let (code, out, err) = run("copy");
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(counts(&v), (6, 0, 0), "{v}");
    assert_eq!(v["backend"], "ray");
    let a = std::fs::read_to_string(dir.join("report/report.json")).unwrap();
    let b = std::fs::read_to_string(local.join("report/report.json")).unwrap();
    let rows = |t: &str| serde_json::from_str::<serde_json::Value>(t).unwrap()["runs"].clone();
    assert_eq!(rows(&a), rows(&b));
    // and a second invocation hands nothing over
    let (code, out, _) = run("error");
    assert_eq!(code, 0);
    assert_eq!(counts(&last_json(&out)), (0, 6, 0));
}
