//! Interrupts, for real: the built `gprl` binary is started on a long job and sent SIGINT or
//! SIGTERM once it is under way; it must stop with exit status 130, say what it kept, and leave
//! no temporary `.NAME.tmp-PID-N` entries behind.
#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gprl-int-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Start gprl with stderr read line by line on a thread (progress bars use `\r`, so both
/// `\r` and `\n` end a line); every line comes back through the channel.
fn start(args: &[&str], cwd: &Path) -> (Child, mpsc::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start gprl");
    let err = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(err);
        let mut buf = Vec::new();
        loop {
            buf.clear();
            match r.read_until(b'\n', &mut buf) {
                Ok(0) | Err(_) => break,
                Ok(_) => {
                    for part in String::from_utf8_lossy(&buf).split('\r') {
                        let line = part.trim_end().to_string();
                        if !line.is_empty() && tx.send(line).is_err() {
                            return;
                        }
                    }
                }
            }
        }
    });
    (child, rx)
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .expect("run kill")
        .success();
    assert!(ok, "kill {sig} failed");
}

/// Wait for the process to exit (killing it after `limit`); returns (code, stdout, stderr lines).
fn finish(
    mut child: Child,
    rx: &mpsc::Receiver<String>,
    limit: Duration,
) -> (Option<i32>, String, Vec<String>) {
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("gprl did not stop within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut out = String::new();
    use std::io::Read;
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    // The reader thread ends with the pipe; collect what it read.
    let mut lines = Vec::new();
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(5)) {
        lines.push(l);
    }
    (status.code(), out, lines)
}

/// Poll until `cond` holds (or panic after `limit`, killing the child).
fn wait_for(child: &mut Child, limit: Duration, what: &str, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        if let Some(s) = child.try_wait().unwrap() {
            panic!("gprl exited ({s}) before {what}");
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("timed out waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Poll the child's stderr until a line contains `needle` (or panic after 300 s); the lines read.
fn wait_for_line(child: &mut Child, rx: &mpsc::Receiver<String>, needle: &str) -> Vec<String> {
    let mut seen = Vec::new();
    wait_for(child, Duration::from_secs(300), needle, || {
        while let Ok(l) = rx.try_recv() {
            seen.push(l);
        }
        seen.iter().any(|l| l.contains(needle))
    });
    seen
}

fn temp_entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-") || n.starts_with(".gprl-probe"))
        .collect()
}

#[test]
fn sigint_during_train_keeps_an_evaluable_partial_run_and_exits_130() {
    let root = tmp("train");
    let (mut child, rx) = start(
        &[
            "train",
            "--preset",
            "cartpole-dqn-mlp",
            "--episodes",
            "1000000",
            "--out",
            "runs/a",
            "--json",
        ],
        &root,
    );
    // The run folder is reserved (as a hidden temporary folder) before training starts.
    let runs = root.join("runs");
    wait_for(
        &mut child,
        Duration::from_secs(120),
        "the run's tmp folder",
        || runs.is_dir() && !temp_entries(&runs).is_empty(),
    );
    // Let a few episodes finish.
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    let (code, out, err) = finish(child, &rx, Duration::from_secs(120));
    assert_eq!(code, Some(130), "stderr: {err:?}");
    let last = err.last().cloned().unwrap_or_default();
    assert!(
        last.starts_with("error: interrupted: training stopped after")
            && last.contains("kept the partial run in runs/a")
            && last.contains("gprl eval --run runs/a"),
        "{err:?}"
    );
    // --json: the error object is the last line of stdout.
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(v["error"].as_str().unwrap().starts_with("interrupted: "));
    assert!(temp_entries(&runs).is_empty(), "{:?}", temp_entries(&runs));
    // The partial run: marked, not evaluated, and its checkpoint loads.
    let dir = runs.join("a");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["interrupted"], "training");
    assert!(s["eval"].is_null());
    let episodes = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(
        episodes.lines().count() as u64,
        1 + s["train_episodes"].as_u64().unwrap()
    );
    let ev = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(["eval", "--run", "runs/a", "--episodes", "2", "--json"])
        .current_dir(&root)
        .output()
        .unwrap();
    assert_eq!(ev.status.code(), Some(0), "{ev:?}");
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&ev.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(v["episodes"], 2);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn sigterm_during_compare_keeps_finished_runs_and_abandons_those_in_flight() {
    let root = tmp("compare");
    // A DQN run far too long to finish beside a random baseline that finishes in seconds.
    let preset = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/cartpole-dqn-mlp.toml"
    ))
    .unwrap();
    let long = preset
        .replace(
            "name = \"cartpole-dqn-mlp\"",
            "name = \"cartpole-dqn-long\"",
        )
        .replace("episodes = 1000\n", "episodes = 1000000\n")
        .replace("total_timesteps = 50000", "total_timesteps = 100000000");
    assert!(long.contains("episodes = 1000000\n"));
    std::fs::write(root.join("long.toml"), long).unwrap();
    let (mut child, rx) = start(
        &[
            "compare",
            "--suite",
            "cartpole",
            "--presets",
            "long.toml,cartpole-random",
            "--seeds",
            "1",
            "--threads",
            "2",
            "--out",
            "out/cmp",
        ],
        &root,
    );
    let seen = wait_for_line(&mut child, &rx, "done: cartpole-random");
    signal(&child, "-TERM");
    let (code, _, err) = finish(child, &rx, Duration::from_secs(120));
    assert_eq!(code, Some(130), "stderr: {seen:?} {err:?}");
    let last = err.last().cloned().unwrap_or_default();
    assert!(
        last.starts_with("error: interrupted: kept the 1 finished run(s) of 2 in out/cmp")
            && last.contains("abandoned the 1 run(s) in flight and the 0 not started"),
        "{err:?}"
    );
    let out = root.join("out");
    assert!(temp_entries(&out).is_empty(), "{:?}", temp_entries(&out));
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("cmp").join("report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(r["runs"].as_array().unwrap().len(), 1);
    assert_eq!(r["runs"][0]["preset"], "cartpole-random");
    assert_eq!(
        r["interrupted"],
        serde_json::json!({ "finished": 1, "abandoned": 1, "not_started": 0 })
    );
    let md = std::fs::read_to_string(out.join("cmp").join("tables.md")).unwrap();
    assert!(md.contains("Interrupted: 1 of 2 runs finished"), "{md}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn sigint_during_plan_stops_at_once_and_writes_nothing() {
    let root = tmp("plan");
    let (mut child, rx) = start(
        &[
            "plan",
            "--env",
            "Pendulum-v1",
            "--episodes",
            "1000",
            "--plot",
            "actions.png",
            "--render",
            "p.gif",
        ],
        &root,
    );
    let mut seen = Vec::new();
    wait_for(
        &mut child,
        Duration::from_secs(60),
        "the plan to start",
        || {
            while let Ok(l) = rx.try_recv() {
                seen.push(l);
            }
            seen.iter().any(|l| l.starts_with("MPC on Pendulum-v1"))
        },
    );
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "-INT");
    let (code, _, err) = finish(child, &rx, Duration::from_secs(30));
    assert_eq!(code, Some(130), "{err:?}");
    let last = err.last().cloned().unwrap_or_default();
    assert!(
        last.starts_with("error: interrupted: stopped at once"),
        "{err:?}"
    );
    let left: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&root).unwrap();
}

/// The columns of episodes.csv that do not depend on wall time.
fn episodes_without_wall(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("episodes.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{},{},{},{}", f[0], f[1], f[2], f[3], f[5])
        })
        .collect()
}

#[test]
fn a_sac_run_interrupted_and_resumed_equals_the_run_that_never_stopped() {
    let root = tmp("resume");
    // A small SAC on Pendulum: 30 episodes of 200 steps, small networks.
    let cfg = "name = \"pendulum-sac-small\"\nenv = \"Pendulum-v1\"\nepisodes = 30\n\
               eval_episodes = 2\n\n[agent]\ntype = \"sac\"\nnet_arch = [32, 32]\n\
               batch_size = 64\nlearning_starts = 200\ntotal_timesteps = 6000\n";
    std::fs::write(root.join("small.toml"), cfg).unwrap();
    let whole = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args([
            "train",
            "--config",
            "small.toml",
            "--out",
            "runs/whole",
            "--json",
        ])
        .current_dir(&root)
        .output()
        .unwrap();
    assert_eq!(whole.status.code(), Some(0), "{whole:?}");
    // The same run, saving a resume point after every episode, stopped midway.
    let (mut child, rx) = start(
        &[
            "train",
            "--config",
            "small.toml",
            "--out",
            "runs/cut",
            "--resume-every",
            "0",
            "--json",
        ],
        &root,
    );
    let runs = root.join("runs");
    wait_for(
        &mut child,
        Duration::from_secs(300),
        "a few resume points",
        || {
            temp_entries(&runs).iter().any(|t| {
                std::fs::read_to_string(runs.join(t).join("resume.json"))
                    .ok()
                    .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
                    .is_some_and(|v| v["next_episode"].as_u64().unwrap_or(0) >= 5)
            })
        },
    );
    signal(&child, "-INT");
    let (code, _, err) = finish(child, &rx, Duration::from_secs(120));
    assert_eq!(code, Some(130), "stderr: {err:?}");
    let last = err.last().cloned().unwrap_or_default();
    assert!(last.contains("gprl train --resume runs/cut"), "{err:?}");
    let cut = runs.join("cut");
    assert!(cut.join("resume.json").is_file());
    // Resume: finishes the run in place, with the uninterrupted run's numbers.
    let resumed = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(["train", "--resume", "runs/cut", "--json"])
        .current_dir(&root)
        .output()
        .unwrap();
    assert_eq!(resumed.status.code(), Some(0), "{resumed:?}");
    assert!(
        !cut.join("resume.json").exists(),
        "a finished run keeps no resume point"
    );
    assert_eq!(
        episodes_without_wall(&cut),
        episodes_without_wall(&runs.join("whole"))
    );
    let ck = |d: &Path| std::fs::read_to_string(d.join("checkpoint.json")).unwrap();
    assert!(ck(&cut) == ck(&runs.join("whole")), "checkpoints differ");
    let eval = |d: &Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        s["eval"]["returns"].clone()
    };
    assert_eq!(eval(&cut), eval(&runs.join("whole")));
    assert!(temp_entries(&runs).is_empty(), "{:?}", temp_entries(&runs));
    // A finished run has nothing to resume; a non-resumable agent is refused by name.
    let again = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(["train", "--resume", "runs/cut"])
        .current_dir(&root)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(1));
    let msg = String::from_utf8_lossy(&again.stderr);
    assert!(msg.contains("holds a finished run"), "{msg}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn sigint_during_a_sweep_keeps_finished_runs_and_the_next_invocation_keeps_them() {
    let root = tmp("sweep");
    // A DQN run far too long to finish beside a random baseline that finishes in a second.
    let preset = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/cartpole-dqn-mlp.toml"
    ))
    .unwrap();
    let long = preset
        .replace(
            "name = \"cartpole-dqn-mlp\"",
            "name = \"cartpole-dqn-long\"",
        )
        .replace("episodes = 1000\n", "episodes = 1000000\n")
        .replace("total_timesteps = 50000", "total_timesteps = 100000000");
    std::fs::write(root.join("long.toml"), long).unwrap();
    std::fs::write(
        root.join("sweep.toml"),
        "name = \"int\"\npresets = [\"long.toml\", \"cartpole-random\"]\nseeds = 1\n\
         [preset.\"cartpole-random\".set]\nepisodes = 50\neval_episodes = 2\n",
    )
    .unwrap();
    let args = [
        "sweep",
        "run",
        "sweep.toml",
        "--threads",
        "2",
        "--out",
        "out/sw",
    ];
    let (mut child, rx) = start(&args, &root);
    let seen = wait_for_line(&mut child, &rx, "done: cartpole-random");
    signal(&child, "-INT");
    let (code, _, err) = finish(child, &rx, Duration::from_secs(120));
    assert_eq!(code, Some(130), "stderr: {seen:?} {err:?}");
    let last = err.last().cloned().unwrap_or_default();
    assert!(
        last.starts_with("error: interrupted: kept the 1 finished run(s) of 2 in out/sw")
            && last.contains("dropped the 1 run(s) in flight"),
        "{err:?}"
    );
    let out = root.join("out").join("sw");
    assert!(temp_entries(&out.join("runs")).is_empty());
    let runs: Vec<_> = std::fs::read_dir(out.join("runs")).unwrap().collect();
    assert_eq!(runs.len(), 1, "only the finished run has a folder");
    let md = std::fs::read_to_string(out.join("report").join("tables.md")).unwrap();
    assert!(md.contains("Interrupted: 1 of 2 runs finished"), "{md}");
    // the finished run is known as finished to the next invocation
    let plan = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(["sweep", "plan", "sweep.toml", "--out", "out/sw", "--json"])
        .current_dir(&root)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(
        String::from_utf8_lossy(&plan.stdout)
            .lines()
            .last()
            .unwrap(),
    )
    .unwrap();
    let states: Vec<&str> = v["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["missing", "finished"]);
    std::fs::remove_dir_all(&root).unwrap();
}
