//! End-to-end tests of the `gprl` binary: JSON summaries and one-line errors with non-zero exits.

use std::process::Command;

fn gprl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gprl"))
        .args(args)
        .output()
        .expect("run gprl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn last_json(stdout: &str) -> serde_json::Value {
    let line = stdout.lines().last().expect("no stdout");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

fn assert_one_line_error(args: &[&str], want: &str) {
    let (code, _, err) = gprl(args);
    assert_ne!(code, 0, "{args:?} should fail");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "{args:?}: expected one error line, got {err:?}"
    );
    assert!(
        lines[0].starts_with("error: ") && lines[0].contains(want),
        "{args:?}: {err}"
    );
}

#[test]
fn env_list_json() {
    let (code, out, _) = gprl(&["env", "list", "--json"]);
    assert_eq!(code, 0);
    let v = last_json(&out);
    let names: Vec<&str> = v["envs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for n in [
        "CartPole-v1",
        "Acrobot-v1",
        "MountainCar-v0",
        "Pendulum-v1",
        "LunarLander-v3",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
}

#[test]
fn env_rollout_json_lines_and_summary() {
    let (code, out, _) = gprl(&[
        "env",
        "rollout",
        "--env",
        "CartPole-v1",
        "--seed",
        "3",
        "--policy",
        "random",
        "--episodes",
        "2",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v = last_json(&out);
    assert_eq!(v["episodes"], 2);
    let steps = out.lines().filter(|l| l.contains("\"next_obs\"")).count() as f64;
    let mean_len = v["mean_length"].as_f64().unwrap();
    assert!(
        (steps / 2.0 - mean_len).abs() < 1e-9,
        "{steps} step lines vs mean length {mean_len}"
    );
    // CartPole pays 1 per step: return equals length.
    assert_eq!(v["mean_return"].as_f64().unwrap(), mean_len);
}

#[test]
fn env_errors_are_one_line() {
    assert_one_line_error(
        &["env", "rollout", "--env", "NoSuchEnv-v0"],
        "unknown environment",
    );
    assert_one_line_error(
        &["env", "rollout", "--env", "CartPole-v1", "--state", "1,2"],
        "expected length 4",
    );
    assert_one_line_error(
        &["env", "rollout", "--env", "CartPole-v1", "--actions", "5"],
        "outside the action space",
    );
    assert_one_line_error(
        &["env", "rollout", "--env", "Pendulum-v1", "--actions", "3.5"],
        "outside the action space",
    );
}
