//! `gprl demos record` and `gprl imitate --method`: the demonstration file's round trip through
//! the CLI, every bad input as one clear error with nothing half-written, and a short continuous
//! imitation run whose folder `gprl eval` evaluates.

use std::path::{Path, PathBuf};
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

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gprl-demos-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn last_json(out: &str) -> serde_json::Value {
    serde_json::from_str(out.lines().last().expect("stdout")).expect("JSON last line")
}

/// One error line, exit 1, and the JSON error mentions `what`.
fn one_error(args: &[&str], what: &str) {
    let (code, out, err) = gprl(args);
    assert_eq!(code, 1, "{args:?}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(errors[0].contains(what), "{args:?}: {err}");
    assert!(last_json(&out)["error"].as_str().unwrap().contains(what));
}

fn only_entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn record_writes_a_file_that_imitate_reads_and_eval_evaluates() {
    let d = tmp("flow");
    let f = d.join("pendulum.json");
    let fs = f.to_str().unwrap();
    let (code, out, err) = gprl(&[
        "demos",
        "record",
        "--env",
        "Pendulum-v1",
        "--episodes",
        "2",
        "--out",
        fs,
        "--seed",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["episodes"], 2);
    assert!(v["mean_return"].as_f64().unwrap() > -400.0, "{v}");
    // Never overwrites.
    one_error(
        &[
            "demos",
            "record",
            "--env",
            "Pendulum-v1",
            "--episodes",
            "1",
            "--out",
            fs,
            "--json",
        ],
        "refusing to overwrite",
    );
    // Round trip: the file reads back as a demonstration set.
    let text = std::fs::read_to_string(&f).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(j["format"], "gprl-demos");
    assert_eq!(j["episodes"][0]["actions"].as_array().unwrap().len(), 200);
    // A short BC run into a run folder, then gprl eval on it.
    let run = d.join("bc-run");
    let rs = run.to_str().unwrap();
    let (code, out, err) = gprl(&[
        "imitate",
        "--method",
        "bc",
        "--env",
        "Pendulum-v1",
        "--demos",
        fs,
        "--seed",
        "0",
        "--out",
        rs,
        "--bc-steps",
        "50",
        "--steps",
        "200",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["summary"]["agent"], "BC");
    for f in [
        "config.toml",
        "checkpoint.json",
        "episodes.csv",
        "summary.json",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }
    let (code, out, err) = gprl(&["eval", "--run", rs, "--episodes", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(last_json(&out)["mean_return"].as_f64().unwrap().is_finite());
    // CSIL and IQ-Learn for a few steps past their warm-up, the same way.
    for m in ["csil", "iqlearn"] {
        let run = d.join(format!("{m}-run"));
        let rs = run.to_str().unwrap();
        let (code, out, err) = gprl(&[
            "imitate",
            "--method",
            m,
            "--env",
            "Pendulum-v1",
            "--demos",
            fs,
            "--seed",
            "0",
            "--out",
            rs,
            "--bc-steps",
            "20",
            "--steps",
            "240",
            "--learning-starts",
            "200",
            "--json",
        ]);
        assert_eq!(code, 0, "{m}: {err}");
        let want = if m == "csil" { "CSIL" } else { "IQ-Learn" };
        assert_eq!(last_json(&out)["summary"]["agent"], want);
        let (code, out, err) = gprl(&["eval", "--run", rs, "--episodes", "1", "--json"]);
        assert_eq!(code, 0, "{err}");
        assert!(last_json(&out)["mean_return"].as_f64().unwrap().is_finite());
    }
    // Demonstrations of another env are refused before anything is written.
    let bad_run = d.join("wrong-env");
    one_error(
        &[
            "imitate",
            "--method",
            "csil",
            "--env",
            "MountainCarContinuous-v0",
            "--demos",
            fs,
            "--out",
            bad_run.to_str().unwrap(),
            "--json",
        ],
        "Pendulum-v1",
    );
    assert!(!bad_run.exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn every_bad_demonstration_file_is_one_clear_error_and_writes_nothing() {
    let d = tmp("bad");
    let good = r#"{"format":"gprl-demos","version":1,"env":"Pendulum-v1","obs_dim":3,"action_dim":1,"action_low":[-2.0],"action_high":[2.0],"expert":"t","seed":0,"episodes":[{"obs":[[1.0,0.0,0.0]],"actions":[[1.0]],"rewards":[-1.0],"next_obs":[[1.0,0.0,0.1]],"terminated":false,"truncated":true}]}"#;
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", String::new(), "empty"),
        ("truncated", good[..good.len() / 2].to_string(), "truncated"),
        (
            "nan",
            good.replace("[[1.0]]", "[[NaN]]"),
            "not a demonstration file",
        ),
        (
            "bounds",
            good.replace("[[1.0]]", "[[2.5]]"),
            "outside the bounds",
        ),
        (
            "dims",
            good.replace("\"obs\":[[1.0,0.0,0.0]]", "\"obs\":[[1.0,0.0]]"),
            "obs has 2 values, expected 3",
        ),
        (
            "none",
            good.replace(r#""episodes":[{"#, r#""episodes":[],"x":[{"#),
            "demonstrations",
        ),
    ];
    for (name, text, what) in cases {
        let f = d.join(format!("{name}.json"));
        std::fs::write(&f, text).unwrap();
        let run = d.join(format!("run-{name}"));
        one_error(
            &[
                "imitate",
                "--method",
                "bc",
                "--env",
                "Pendulum-v1",
                "--demos",
                f.to_str().unwrap(),
                "--out",
                run.to_str().unwrap(),
                "--json",
            ],
            what,
        );
        assert!(!run.exists(), "{name}: a run folder was written");
    }
    // Wrong dimensions against the env (a 2-d action file for Pendulum).
    let f = d.join("wrongdim.json");
    std::fs::write(
        &f,
        good.replace(
            r#""action_dim":1,"action_low":[-2.0],"action_high":[2.0]"#,
            r#""action_dim":2,"action_low":[-2.0,-2.0],"action_high":[2.0,2.0]"#,
        )
        .replace("[[1.0]]", "[[1.0,1.0]]"),
    )
    .unwrap();
    one_error(
        &[
            "imitate",
            "--method",
            "bc",
            "--env",
            "Pendulum-v1",
            "--demos",
            f.to_str().unwrap(),
            "--out",
            d.join("r").to_str().unwrap(),
            "--json",
        ],
        "dimensions",
    );
    // No temporary files left beside the inputs.
    assert!(
        only_entries(&d).iter().all(|n| !n.starts_with('.')),
        "{:?}",
        only_entries(&d)
    );
    // LunarLanderContinuous has no committed expert: the error names the flag, nothing written.
    let out = d.join("llc.json");
    one_error(
        &[
            "demos",
            "record",
            "--env",
            "LunarLanderContinuous-v3",
            "--episodes",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ],
        "--expert",
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}
