//! Bad input through the `gprl` binary, the cases of docs/design/bad-input.md that cli.rs does
//! not already run end to end: each is one `error: ` line on stderr and a non-zero exit.

use std::path::PathBuf;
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

/// `args` fail with exit status 1 and exactly one error line, the last, containing `want`.
fn refused(args: &[&str], want: &str) {
    let (code, _, err) = gprl(args);
    assert_eq!(code, 1, "{args:?}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: {err:?}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains(want),
        "{args:?}: {err}"
    );
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gprl_bad_input_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

fn s(p: &std::path::Path) -> String {
    p.display().to_string()
}

/// A short run of `preset` (`episodes` training, 1 evaluation) in a fresh folder.
fn short_run(preset: &str, name: &str, episodes: &str) -> PathBuf {
    let dir = tmp(name);
    let (code, _, err) = gprl(&[
        "train",
        "--preset",
        preset,
        "--episodes",
        episodes,
        "--eval-episodes",
        "1",
        "--out",
        &s(&dir),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    dir
}

fn edit_checkpoint(dir: &std::path::Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("checkpoint.json");
    let mut ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    edit(&mut ck);
    std::fs::write(&p, ck.to_string()).unwrap();
}

fn copy_run(from: &std::path::Path, name: &str) -> PathBuf {
    let to = tmp(name);
    std::fs::create_dir_all(&to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    to
}

#[test]
fn gpq_checkpoint_with_the_wrong_number_of_models_is_refused() {
    let run = short_run("chain-gpq-exact", "gpq_models", "3");
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("checkpoint.json")).unwrap())
            .unwrap();
    let models = ck["agent"]["models"].as_array().unwrap().clone();
    assert!(!models.is_empty());
    for n in [0, models.len() + 1, models.len() + 2] {
        let bad = copy_run(&run, &format!("gpq_models_{n}"));
        edit_checkpoint(&bad, |ck| {
            ck["agent"]["models"] =
                serde_json::Value::Array(models.iter().cycle().take(n).cloned().collect());
        });
        refused(
            &["eval", "--run", &s(&bad), "--episodes", "1"],
            &format!("found {n}"),
        );
    }
}

#[test]
fn checkpoint_with_negative_normalisation_variance_is_refused() {
    // cartpole-random normalises observations, so its checkpoint holds obs_stats
    let run = short_run("cartpole-random", "neg_var", "2");
    edit_checkpoint(&run, |ck| {
        ck["obs_stats"]["var"][1] = serde_json::json!(-1.0)
    });
    refused(
        &["eval", "--run", &s(&run), "--episodes", "1"],
        "obs_stats.var[1] = -1: must be finite and non-negative",
    );
}

#[test]
fn unknown_keys_in_unit_agent_and_exploration_tables_are_refused() {
    let random = tmp("random_lr.toml");
    std::fs::write(
        &random,
        "name = \"t\"\nenv = \"CartPole-v1\"\nepisodes = 2\n[agent]\ntype = \"random\"\nlr = 0.1\n",
    )
    .unwrap();
    refused(&["train", "--config", &s(&random)], "lr");
    let preset = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/chain-gpq-exact.toml"
    ))
    .unwrap();
    let thompson = tmp("thompson_beta.toml");
    let text = preset.replace(
        "exploration = { type = \"thompson\" }",
        "exploration = { type = \"thompson\", beta = 2.0 }",
    );
    assert_ne!(text, preset);
    std::fs::write(&thompson, text).unwrap();
    refused(&["train", "--config", &s(&thompson)], "`beta`");
}

#[test]
fn gp_predict_refuses_duplicate_column_names() {
    let train = tmp("dup_train.csv");
    let mut csv = String::from("x1,x2,y\n");
    for i in 0..12 {
        let x = i as f64 / 4.0;
        csv += &format!("{x},{},{}\n", (x * 0.7).cos(), x.sin());
    }
    std::fs::write(&train, csv).unwrap();
    let model = tmp("dup_model.json");
    let (code, _, err) = gprl(&[
        "gp",
        "fit",
        "--data",
        &s(&train),
        "--target",
        "y",
        "--out",
        &s(&model),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let test = tmp("dup_test.csv");
    std::fs::write(&test, "x1,x1\n0.5,0.7\n1.5,1.7\n").unwrap();
    let pred = tmp("dup_pred.csv");
    refused(
        &[
            "gp",
            "predict",
            "--model",
            &s(&model),
            "--data",
            &s(&test),
            "--out",
            &s(&pred),
        ],
        "duplicate column name 'x1'",
    );
    assert!(!pred.exists());
}

#[test]
fn seed_sequences_past_u64_max_are_refused_not_wrapped() {
    let max = u64::MAX.to_string();
    let first_ok = (u64::MAX - 9).to_string();
    refused(
        &[
            "optimize",
            "--function",
            "rastrigin",
            "--seed",
            &max,
            "--seeds",
            "10",
        ],
        &format!("the first seed can be at most {first_ok}"),
    );
    refused(
        &["plan", "--seed", &max, "--episodes", "2"],
        "would pass the largest seed",
    );
    // the largest seeds themselves are fine
    let (code, out, err) = gprl(&[
        "optimize",
        "--function",
        "rastrigin",
        "--seed",
        &first_ok,
        "--seeds",
        "10",
        "--iters",
        "2",
        "--samples",
        "8",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    let seeds: Vec<u64> = v["per_seed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds.len(), 10);
    assert_eq!(seeds.last(), Some(&u64::MAX));
}

#[test]
fn unwritable_run_and_report_folders_are_refused_before_the_run() {
    let t0 = std::time::Instant::now();
    // a million episodes: refused before the first one
    refused(
        &[
            "train",
            "--preset",
            "cartpole-dqn-mlp",
            "--episodes",
            "1000000",
            "--out",
            "/proc/gprl-no/run",
        ],
        "run directory /proc/gprl-no/run: cannot create /proc/gprl-no",
    );
    refused(
        &[
            "compare",
            "--suite",
            "cartpole",
            "--presets",
            "cartpole-random",
            "--out",
            "/proc/gprl-no/cmp",
        ],
        "--out /proc/gprl-no/cmp: cannot create /proc/gprl-no",
    );
    refused(
        &["compare", "--suite", "blackbox", "--out", "/proc/cmp"],
        "--out /proc/cmp: cannot write in /proc",
    );
    assert!(t0.elapsed().as_secs_f64() < 10.0);
}

#[test]
fn angles_beyond_a_million_radians_are_refused() {
    refused(
        &[
            "env",
            "rollout",
            "--env",
            "Pendulum-v1",
            "--state",
            "1e300,0",
            "--actions",
            "0,0",
        ],
        "an angle must lie within ±1e6 rad",
    );
    refused(
        &[
            "env",
            "rollout",
            "--env",
            "Acrobot-v1",
            "--state",
            "0,-2e6,0,0",
            "--actions",
            "0",
        ],
        "at index 1",
    );
    let (code, _, err) = gprl(&[
        "env",
        "rollout",
        "--env",
        "Pendulum-v1",
        "--state",
        "3.1,0",
        "--actions",
        "2,2,-2",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn counts_that_size_memory_are_refused_before_allocating() {
    let t0 = std::time::Instant::now();
    let run = short_run("cartpole-random", "eval_huge", "1");
    refused(
        &["eval", "--run", &s(&run), "--episodes", "100000000000"],
        "would need about",
    );
    // refused before the training, leaving no temporary folder
    let out = tmp("huge_eval_run");
    refused(
        &[
            "train",
            "--preset",
            "cartpole-random",
            "--eval-episodes",
            "100000000000",
            "--out",
            &s(&out),
        ],
        "eval_episodes = 100000000000 episodes would need about",
    );
    assert!(!out.exists());
    let dqn = |name: &str, line: &str| {
        let p = tmp(name);
        std::fs::write(
            &p,
            format!(
                "name = \"t\"\nenv = \"CartPole-v1\"\nepisodes = 2\n[agent]\ntype = \"dqn\"\n{line}\n"
            ),
        )
        .unwrap();
        p
    };
    let buffer = dqn("dqn_buffer.toml", "buffer_size = 100000000000");
    refused(
        &["train", "--config", &s(&buffer), "--out", &s(&tmp("dqn_b"))],
        "DQN with buffer_size = 100000000000",
    );
    let arch = dqn("dqn_arch.toml", "net_arch = [100000000, 100000000]");
    refused(
        &["train", "--config", &s(&arch), "--out", &s(&tmp("dqn_a"))],
        "would need about",
    );
    for args in [
        &["compare", "--suite", "cartpole", "--seeds", "1000000000"][..],
        &["compare", "--suite", "blackbox", "--seeds", "1000000000"],
        &["compare", "--suite", "mpc", "--episodes", "1000000000"],
    ] {
        let out = tmp("huge_compare");
        let mut a = args.to_vec();
        let o = s(&out);
        a.extend(["--out", &o]);
        refused(&a, "would need about");
        assert!(!out.exists());
    }
    assert!(t0.elapsed().as_secs_f64() < 30.0);
}

#[test]
fn compare_refuses_zero_threads_and_zero_evaluation_episodes() {
    refused(
        &["compare", "--suite", "cartpole", "--threads", "0"],
        "--threads must be at least 1",
    );
    refused(
        &["compare", "--suite", "cartpole", "--eval-episodes", "0"],
        "--eval-episodes must be at least 1",
    );
}

#[test]
fn compare_folders_are_published_whole_with_nothing_left_beside_them() {
    let root = tmp("whole");
    std::fs::create_dir_all(&root).unwrap();
    let out = root.join("bb");
    let (code, stdout, err) = gprl(&[
        "compare",
        "--suite",
        "blackbox",
        "--seeds",
        "1",
        "--out",
        &s(&out),
        "--json",
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let figures = v["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 10);
    for f in figures {
        let f = f.as_str().unwrap();
        assert!(f.starts_with(&s(&out)), "{f}");
        assert!(std::path::Path::new(f).is_file(), "{f}");
    }
    assert!(out.join("blackbox.json").is_file() && out.join("blackbox.md").is_file());
    let names: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bb"]);
}

#[test]
fn the_csil_suite_refuses_bad_options_before_writing_anything() {
    let dir = tmp("csil-suite");
    let d = s(&dir);
    let cases: [(&[&str], &str); 7] = [
        (&["--tasks", "cartpole"], "task = cartpole"),
        (&["--steps", "0"], "--steps must be at least 1"),
        (&["--methods", "gail"], "method = gail"),
        (&["--demos", "0"], "demos = 0"),
        (
            &["--presets", "pendulum-sac"],
            "--presets does not apply to --suite csil (it is for cartpole, lunarlander, pendulum, \
             mountaincarcontinuous, lunarlandercontinuous, mbrl; --suite csil takes --threads, \
             --tasks, --demos, --methods, --steps, --expert, --seeds, --out)",
        ),
        (&["--expert", "nope"], "must be TASK=EXPERT"),
        (
            &["--tasks", "lunarlandercontinuous"],
            "no default expert for LunarLanderContinuous-v3",
        ),
    ];
    for (extra, want) in cases {
        let mut args = vec!["compare", "--suite", "csil", "--out", &d];
        args.extend_from_slice(extra);
        refused(&args, want);
        assert!(!dir.exists(), "{extra:?} wrote {d}");
    }
    // and a csil-only option on another suite
    refused(
        &[
            "compare", "--suite", "cartpole", "--demos", "5", "--out", &d,
        ],
        "--demos does not apply to --suite cartpole",
    );
}
