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
    // Progress lines may come first; the error itself is one line, the last.
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(
        errors.len(),
        1,
        "{args:?}: expected one error line, got {err:?}"
    );
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains(want),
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

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gprl_cli_test_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn write_csv(name: &str, n: usize, with_y: bool) -> String {
    let mut s = String::from(if with_y { "a,b,y\n" } else { "a,b\n" });
    for i in 0..n {
        let a = -2.0 + 4.0 * i as f64 / n as f64;
        let b = (i as f64 * 0.37).sin();
        if with_y {
            // deterministic pseudo-noise of size ~0.05
            let noise = 0.05 * ((i as f64 * 12.9898).sin() * 43758.5453).fract();
            s += &format!("{a},{b},{}\n", a.sin() + 0.5 * b + noise);
        } else {
            s += &format!("{a},{b}\n");
        }
    }
    let p = tmp(name);
    std::fs::write(&p, s).unwrap();
    p.display().to_string()
}

#[test]
fn gp_fit_predict_round_trip() {
    let train = write_csv("train.csv", 60, true);
    let test = write_csv("test.csv", 20, true);
    for model in ["exact", "svgp", "dgp"] {
        let m = tmp(&format!("{model}.json")).display().to_string();
        let mut args = vec![
            "gp", "fit", "--data", &train, "--target", "y", "--model", model, "--out", &m, "--json",
        ];
        if model != "exact" {
            args.extend(["--inducing", "20", "--iters", "150", "--lr", "0.05"]);
        }
        if model == "dgp" {
            args.extend(["--layers", "2"]);
        }
        let (code, out, err) = gprl(&args);
        assert_eq!(code, 0, "{model}: {err}");
        let v = last_json(&out);
        assert!(v["objective"].as_f64().unwrap().is_finite(), "{model}: {v}");
        assert!(
            v["hyperparameters"]["likelihood.variance"]
                .as_f64()
                .unwrap()
                > 0.0,
            "{model}: {v}"
        );
        let p = tmp(&format!("{model}_pred.csv")).display().to_string();
        let (code, out, err) = gprl(&[
            "gp", "predict", "--model", &m, "--data", &test, "--out", &p, "--json",
        ]);
        assert_eq!(code, 0, "{model}: {err}");
        let v = last_json(&out);
        assert_eq!(v["n"], 20);
        let rmse = v["rmse"].as_f64().unwrap();
        // y has standard deviation ~0.8 over the inputs: a fitted GP does far better than that.
        assert!(rmse < 0.25, "{model}: test RMSE {rmse}");
        let csv = std::fs::read_to_string(&p).unwrap();
        assert!(csv.starts_with("a,b,mean,variance,variance_y"), "{csv}");
        assert_eq!(csv.lines().count(), 21);
    }
}

#[test]
fn gp_bad_input_is_one_line_error() {
    let train = write_csv("train_e.csv", 10, true);
    let no_y = write_csv("no_y.csv", 10, false);
    let empty = tmp("empty.csv");
    std::fs::write(&empty, "").unwrap();
    let nan = tmp("nan.csv");
    std::fs::write(&nan, "a,y\n1,2\nNaN,3\n").unwrap();
    let text = tmp("text.csv");
    std::fs::write(&text, "a,y\n1,2\nx,3\n").unwrap();
    let (e, n, t) = (
        empty.display().to_string(),
        nan.display().to_string(),
        text.display().to_string(),
    );
    assert_one_line_error(
        &["gp", "fit", "--data", &train, "--target", "z"],
        "column 'z' not found",
    );
    assert_one_line_error(
        &["gp", "fit", "--data", &no_y, "--target", "y"],
        "column 'y' not found",
    );
    assert_one_line_error(&["gp", "fit", "--data", &e, "--target", "y"], "empty file");
    assert_one_line_error(&["gp", "fit", "--data", &n, "--target", "y"], "non-finite");
    assert_one_line_error(
        &["gp", "fit", "--data", &t, "--target", "y"],
        "not a number",
    );
    assert_one_line_error(
        &["gp", "fit", "--data", "/nonexistent/x.csv", "--target", "y"],
        "cannot read",
    );
    assert_one_line_error(
        &[
            "gp", "fit", "--data", &train, "--target", "y", "--kernel", "se*nope",
        ],
        "unknown kernel",
    );
    // A model fitted on (a, b) cannot predict from a file with only `a`.
    let m = tmp("m_e.json").display().to_string();
    let (code, _, err) = gprl(&["gp", "fit", "--data", &train, "--target", "y", "--out", &m]);
    assert_eq!(code, 0, "{err}");
    let only_a = tmp("only_a.csv");
    std::fs::write(&only_a, "a\n1\n2\n").unwrap();
    assert_one_line_error(
        &[
            "gp",
            "predict",
            "--model",
            &m,
            "--data",
            &only_a.display().to_string(),
        ],
        "column 'b' not found",
    );
    assert_one_line_error(
        &["gp", "predict", "--model", &train, "--data", &train],
        "not a gprl model file",
    );
}

#[test]
fn optimize_and_plan_json() {
    let (code, out, err) = gprl(&[
        "optimize",
        "--function",
        "rastrigin",
        "--dim",
        "2",
        "--method",
        "lbps",
        "--iters",
        "30",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let c = v["final_cost"].as_f64().unwrap();
    assert!((0.0..5.0).contains(&c), "rastrigin d=2 final cost {c}");
    let (code, out, err) = gprl(&[
        "plan",
        "--env",
        "Pendulum-v1",
        "--method",
        "cem",
        "--prior",
        "gp-matern32",
        "--samples",
        "32",
        "--horizon",
        "10",
        "--max-steps",
        "20",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["per_seed"][0]["length"], 20);
    for k in [
        "mean_return",
        "mean_smoothness",
        "mean_power",
        "mean_step_ms",
    ] {
        assert!(v[k].as_f64().unwrap().is_finite(), "{k}: {v}");
    }
}

#[test]
fn control_bad_input_is_one_line_error() {
    assert_one_line_error(&["plan", "--prior", "nope"], "unknown prior");
    assert_one_line_error(&["plan", "--method", "nope"], "nope");
    assert_one_line_error(&["plan", "--lengthscale", "-1"], "lengthscale");
    assert_one_line_error(
        &["plan", "--env", "CartPole-v1", "--max-steps", "5"],
        "CartPole-v1",
    );
    assert_one_line_error(
        &[
            "optimize",
            "--function",
            "rosenbrock",
            "--method",
            "cem",
            "--samples",
            "5",
        ],
        "elite",
    );
    assert_one_line_error(&["optimize", "--function", "nope"], "nope");
    assert_one_line_error(&["gp", "fit"], "required arguments");
}

#[test]
fn step_function_writes_figures_and_dgp_wins() {
    let dir = tmp("step");
    let d = dir.display().to_string();
    let (code, out, err) = gprl(&["gp", "step-function", "--out", &d, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let rmse = |name: &str| {
        v["models"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["name"] == name)
            .unwrap()["test_rmse"]
            .as_f64()
            .unwrap()
    };
    assert!(rmse("dgp") < rmse("svgp"), "{v}");
    for f in [
        "step_function.png",
        "step_function.svg",
        "step_function_layers.png",
        "step_function.json",
    ] {
        let p = dir.join(f);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{} missing",
            p.display()
        );
    }
}

#[test]
fn train_eval_presets() {
    let (code, out, _) = gprl(&["presets", "--json"]);
    assert_eq!(code, 0);
    let v = last_json(&out);
    let names: Vec<&str> = v["presets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"cartpole-gpq-svgp") && names.contains(&"lunarlander-dqn-mlp"),
        "{names:?}"
    );
    let run = tmp("run_chain");
    let r = run.display().to_string();
    let (code, out, err) = gprl(&[
        "train",
        "--preset",
        "chain-gpq-exact",
        "--out",
        &r,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert!(v["summary"]["train_episodes"].as_u64().unwrap() > 0, "{v}");
    for f in [
        "config.toml",
        "episodes.csv",
        "summary.json",
        "checkpoint.json",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let (code, out, err) = gprl(&["eval", "--run", &r, "--episodes", "3", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["episodes"], 3);
    for k in ["mean_return", "std_return", "max_return", "wall_s"] {
        assert!(v[k].as_f64().unwrap().is_finite(), "{k}: {v}");
    }
    // Never overwrite a run.
    let before = std::fs::read_to_string(run.join("summary.json")).unwrap();
    assert_one_line_error(
        &["train", "--preset", "chain-gpq-exact", "--out", &r],
        "refusing to overwrite",
    );
    assert_eq!(
        before,
        std::fs::read_to_string(run.join("summary.json")).unwrap()
    );
}

#[test]
fn rl_bad_input_is_one_line_error() {
    assert_one_line_error(&["train", "--preset", "no-such-preset"], "unknown preset");
    assert_one_line_error(&["eval", "--run", "/nonexistent/run"], "not a run folder");
    let bad = tmp("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nenv = \"CartPole-v1\"\nbogus_key = 3\n").unwrap();
    assert_one_line_error(
        &["train", "--config", &bad.display().to_string()],
        "bogus_key",
    );
    let broken = tmp("broken.toml");
    std::fs::write(&broken, "name = [unclosed\n").unwrap();
    assert_one_line_error(
        &["train", "--config", &broken.display().to_string()],
        "broken.toml",
    );
}

#[test]
fn exact_gp_on_noiseless_data_saves_and_reloads() {
    // The fitted noise reaches its lower bound; the saved model must still load and predict.
    let p = tmp("noiseless.csv");
    let mut s = String::from("x,y\n");
    for i in 0..30 {
        let x = i as f64 / 10.0;
        s += &format!("{x},{}\n", x.sin());
    }
    std::fs::write(&p, s).unwrap();
    let d = p.display().to_string();
    let m = tmp("noiseless.json").display().to_string();
    let (code, _, err) = gprl(&["gp", "fit", "--data", &d, "--target", "y", "--out", &m]);
    assert_eq!(code, 0, "{err}");
    let out = tmp("noiseless_pred.csv").display().to_string();
    let (code, stdout, err) = gprl(&[
        "gp", "predict", "--model", &m, "--data", &d, "--out", &out, "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let rmse = last_json(&stdout)["rmse"].as_f64().unwrap();
    assert!(rmse < 1e-3, "interpolating GP: training RMSE {rmse}");
}

#[test]
fn compare_merge_pools_reports_and_rejects_bad_ones() {
    let a = tmp("cmp_random");
    let b = tmp("cmp_dqn");
    // the same agent under a second preset name (a merged report with one agent at two budgets)
    let c = tmp("cmp_random_b");
    let cfg_b = tmp("cartpole-random-b.toml");
    let random_cfg = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/cartpole-random.toml"
    ))
    .unwrap();
    assert!(random_cfg.contains("name = \"cartpole-random\""));
    std::fs::write(
        &cfg_b,
        random_cfg.replace("name = \"cartpole-random\"", "name = \"cartpole-random-b\""),
    )
    .unwrap();
    let cfg_b = cfg_b.display().to_string();
    for (dir, preset) in [
        (&a, "cartpole-random"),
        (&b, "cartpole-dqn-linear"),
        (&c, cfg_b.as_str()),
    ] {
        let d = dir.display().to_string();
        let (code, _, err) = gprl(&[
            "compare",
            "--suite",
            "cartpole",
            "--presets",
            preset,
            "--seeds",
            "2",
            "--train-episodes",
            "2",
            "--eval-episodes",
            "5",
            "--threads",
            "1",
            "--out",
            &d,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        assert!(dir.join("report.json").is_file());
    }
    let ra = a.join("report.json").display().to_string();
    let rb = b.join("report.json").display().to_string();
    let rc = c.join("report.json").display().to_string();
    let m3 = tmp("cmp_merged3");
    let (code, _, err) = gprl(&[
        "compare",
        "--suite",
        "cartpole",
        "--merge",
        &format!("{ra},{rb},{rc}"),
        "--out",
        &m3.display().to_string(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let tables = std::fs::read_to_string(m3.join("tables.md")).unwrap();
    let curves = std::fs::read_to_string(m3.join("reward_curves.svg")).unwrap();
    for label in ["RANDOM [cartpole-random]", "RANDOM [cartpole-random-b]"] {
        assert!(
            tables.contains(&format!("| {label} |")),
            "{label}: {tables}"
        );
        assert!(
            curves.contains(label),
            "{label} missing from the reward curves' legend"
        );
    }
    let m = tmp("cmp_merged").display().to_string();
    let (code, out, err) = gprl(&[
        "compare",
        "--suite",
        "cartpole",
        "--merge",
        &format!("{ra},{rb}"),
        "--out",
        &m,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{v}");
    assert!(rows[1]["p_value"].as_f64().is_some(), "{v}");
    assert_one_line_error(
        &[
            "compare",
            "--suite",
            "cartpole",
            "--merge",
            &format!("{ra},{ra}"),
        ],
        "appears in two reports",
    );
    assert_one_line_error(
        &["compare", "--suite", "lunarlander", "--merge", &ra],
        "not Lunarlander",
    );
    let junk = tmp("junk.json");
    std::fs::write(&junk, "{}").unwrap();
    assert_one_line_error(
        &[
            "compare",
            "--suite",
            "cartpole",
            "--merge",
            &junk.display().to_string(),
        ],
        "not a gprl compare report.json",
    );
}

#[test]
fn keep_best_config_writes_checks_and_the_flag_needs_a_check() {
    let mut cfg = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/chain-gpq-exact.toml"
    ))
    .unwrap();
    cfg = cfg.replace(
        "eval_episodes = 10\n",
        "eval_episodes = 10\n\n[solve_check]\nevery_episodes = 5\nepisodes = 3\nthreshold = 2.0\nkeep_best = true\n",
    );
    let cfg_path = tmp("keep_best.toml");
    std::fs::write(&cfg_path, cfg).unwrap();
    let run = tmp("run_keep_best");
    let r = run.display().to_string();
    let (code, out, err) = gprl(&[
        "train",
        "--config",
        cfg_path.to_str().unwrap(),
        "--out",
        &r,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["summary"]["kept_best"], true, "{v}");
    let best = v["summary"]["best_check"]["mean_return"].as_f64().unwrap();
    let checks = std::fs::read_to_string(run.join("checks.csv")).unwrap();
    let means: Vec<f64> = checks
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    // 40 episodes, a check every 5: 8 checks; the best is their max.
    assert_eq!(means.len(), 8, "{checks}");
    assert_eq!(
        best,
        means.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
    let (code, _, err) = gprl(&["compare", "--suite", "cartpole", "--keep-best"]);
    assert_ne!(code, 0);
    assert!(err.contains("--solve-check-every"), "{err}");
}

#[test]
fn sizes_from_user_input_are_checked_before_allocating() {
    assert_one_line_error(
        &["optimize", "--function", "rastrigin", "--dim", "100000000"],
        "would need about",
    );
    assert_one_line_error(
        &[
            "optimize",
            "--function",
            "rastrigin",
            "--iters",
            "1000000000000000000",
        ],
        "would need about",
    );
    assert_one_line_error(&["plan", "--samples", "1000000000"], "would need about");
    assert_one_line_error(&["plan", "--horizon", "100000"], "would need about");
    assert_one_line_error(&["plan", "--threads", "100000"], "threads");
    let train = write_csv("train_big.csv", 20, true);
    assert_one_line_error(
        &[
            "gp", "fit", "--data", &train, "--target", "y", "--model", "dgp", "--hidden", "100000",
        ],
        "would need about",
    );
    assert_one_line_error(
        &[
            "gp",
            "fit",
            "--data",
            &train,
            "--target",
            "y",
            "--model",
            "svgp",
            "--iters",
            "1000000000000000000",
        ],
        "would need about",
    );
    assert_one_line_error(
        &["gp", "fit", "--data", "/dev/zero", "--target", "y"],
        "binary data",
    );
    let dir = tmp("a_dir");
    std::fs::create_dir_all(&dir).unwrap();
    assert_one_line_error(
        &[
            "gp",
            "fit",
            "--data",
            &dir.display().to_string(),
            "--target",
            "y",
        ],
        "a directory",
    );
}

#[test]
fn silently_accepted_input_is_refused() {
    assert_one_line_error(
        &["optimize", "--function", "rastrigin", "--seeds", "0"],
        "--seeds must be at least 1",
    );
    assert_one_line_error(&["plan", "--max-steps", "0"], "max_steps");
    // eval: 0 episodes (checked before the run folder is read)
    let run = tmp("no_run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("config.toml"), "").unwrap();
    assert_one_line_error(
        &[
            "eval",
            "--run",
            &run.display().to_string(),
            "--episodes",
            "0",
        ],
        "--episodes must be at least 1",
    );
    // compare over an existing non-empty folder, and options of other suites
    let full = tmp("cmp_full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("keep.txt"), "x").unwrap();
    let f = full.display().to_string();
    assert_one_line_error(
        &["compare", "--suite", "blackbox", "--out", &f],
        "refusing to overwrite",
    );
    assert_one_line_error(
        &["compare", "--suite", "blackbox", "--merge", "x.json"],
        "--merge does not apply to --suite blackbox",
    );
    assert_one_line_error(
        &["compare", "--suite", "cartpole", "--env", "Pendulum-v1"],
        "--env does not apply",
    );
    assert_eq!(std::fs::read_to_string(full.join("keep.txt")).unwrap(), "x");
    // env render writes GIF: other extensions are refused
    assert_one_line_error(
        &[
            "env",
            "render",
            "--env",
            "CartPole-v1",
            "--out",
            &tmp("x.png").display().to_string(),
        ],
        ".gif",
    );
    // a state far outside the physical range: no null reward
    assert_one_line_error(
        &[
            "env",
            "rollout",
            "--env",
            "Pendulum-v1",
            "--state",
            "0,1e300",
            "--actions",
            "0,0",
        ],
        "non-finite value in reward",
    );
    // options that do not apply to the model
    let train = write_csv("train_na.csv", 12, true);
    assert_one_line_error(
        &[
            "gp",
            "fit",
            "--data",
            &train,
            "--target",
            "y",
            "--inducing",
            "5",
        ],
        "--inducing does not apply to --model exact",
    );
    assert_one_line_error(
        &[
            "gp", "fit", "--data", &train, "--target", "y", "--lr", "0.1",
        ],
        "--lr does not apply to L-BFGS",
    );
    assert_one_line_error(
        &[
            "gp",
            "fit",
            "--data",
            &train,
            "--target",
            "y",
            "--model",
            "svgp",
            "--restarts",
            "2",
        ],
        "--restarts does not apply to --model svgp",
    );
}

#[test]
fn gp_fit_reports_the_iterations_it_ran() {
    let train = write_csv("train_it.csv", 30, true);
    for model in ["svgp", "dgp"] {
        let m = tmp(&format!("it_{model}.json")).display().to_string();
        let (code, out, err) = gprl(
            &[
                "gp", "fit", "--data", &train, "--target", "y", "--model", model, "--iters", "7",
                "--layers", "2", "--out", &m, "--json",
            ]
            .into_iter()
            .filter(|a| model == "dgp" || (*a != "--layers" && *a != "2"))
            .collect::<Vec<_>>(),
        );
        assert_eq!(code, 0, "{model}: {err}");
        assert_eq!(last_json(&out)["iters"], 7, "{model}");
    }
}

#[test]
fn duplicate_column_names_are_refused() {
    let dup = tmp("dup.csv");
    std::fs::write(&dup, "x1,x1,y\n1,2,3\n4,5,6\n").unwrap();
    let d = dup.display().to_string();
    assert_one_line_error(
        &["gp", "fit", "--data", &d, "--target", "y"],
        "duplicate column name 'x1'",
    );
    let train = write_csv("train_dup.csv", 10, true);
    assert_one_line_error(
        &[
            "gp", "fit", "--data", &train, "--target", "y", "--inputs", "a,a",
        ],
        "listed twice",
    );
}

#[test]
fn output_paths_and_counts_are_checked_before_the_run() {
    let t0 = std::time::Instant::now();
    assert_one_line_error(
        &["plan", "--plot", &tmp("x.jpg").display().to_string()],
        ".png or .svg",
    );
    assert_one_line_error(
        &["plan", "--render", &tmp("x.png").display().to_string()],
        ".gif",
    );
    assert_one_line_error(
        &["plan", "--render", "/proc/x.gif"],
        "cannot write in /proc",
    );
    let out = tmp("cmp_mpc0");
    assert_one_line_error(
        &[
            "compare",
            "--suite",
            "mpc",
            "--episodes",
            "0",
            "--out",
            &out.display().to_string(),
        ],
        "--episodes must be at least 1",
    );
    assert!(!out.exists(), "no partial files");
    // all refused up front: far quicker than one MPC episode
    assert!(t0.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn errors_under_json_end_stdout_with_an_error_object() {
    // the tool's own check: exit 1
    let (code, out, err) = gprl(&[
        "optimize",
        "--function",
        "rastrigin",
        "--seeds",
        "0",
        "--json",
    ]);
    assert_eq!(code, 1, "{err}");
    let v = last_json(&out);
    assert!(v["error"].as_str().unwrap().contains("--seeds"), "{v}");
    // a command-line error (clap): exit 2, same object
    let (code, out, err) = gprl(&["optimize", "--function", "nope", "--json"]);
    assert_eq!(code, 2, "{err}");
    let v = last_json(&out);
    assert!(v["error"].as_str().unwrap().contains("nope"), "{v}");
    // without --json stdout stays empty
    let (_, out, _) = gprl(&["optimize", "--function", "rastrigin", "--seeds", "0"]);
    assert!(out.is_empty(), "{out}");
    let (code, out, _) = gprl(&["--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("Exit status"), "{out}");
}

#[test]
fn single_output_files_are_never_overwritten_and_written_atomically() {
    let dir = tmp("no_clobber");
    std::fs::create_dir_all(&dir).unwrap();
    let train = write_csv("no_clobber_train.csv", 20, true);
    let keep = |name: &str| {
        let p = dir.join(name);
        std::fs::write(&p, "keep").unwrap();
        p.display().to_string()
    };
    let t0 = std::time::Instant::now();
    let m = keep("model.json");
    assert_one_line_error(
        &["gp", "fit", "--data", &train, "--target", "y", "--out", &m],
        "exists; refusing to overwrite",
    );
    let p = keep("pred.csv");
    assert_one_line_error(
        &[
            "gp", "predict", "--model", &m, "--data", &train, "--out", &p,
        ],
        "exists; refusing to overwrite",
    );
    let g = keep("ep.gif");
    assert_one_line_error(
        &["env", "render", "--env", "CartPole-v1", "--out", &g],
        "exists; refusing to overwrite",
    );
    let plot = keep("plan.png");
    assert_one_line_error(&["plan", "--plot", &plot], "exists; refusing to overwrite");
    let gif = keep("plan.gif");
    assert_one_line_error(&["plan", "--render", &gif], "exists; refusing to overwrite");
    // refused before the work starts (no MPC episode, no fit)
    assert!(t0.elapsed().as_secs_f64() < 5.0);
    for f in [&m, &p, &g, &plot, &gif] {
        assert_eq!(std::fs::read_to_string(f).unwrap(), "keep", "{f}");
    }
    // New files are written whole, and no temporary file is left beside them.
    let fresh = tmp("fresh_out");
    let _ = std::fs::remove_dir_all(&fresh);
    let s = |n: &str| fresh.join(n).display().to_string();
    let (m2, p2, g2) = (s("m.json"), s("p.csv"), s("e.gif"));
    for args in [
        vec!["gp", "fit", "--data", &train, "--target", "y", "--out", &m2],
        vec![
            "gp", "predict", "--model", &m2, "--data", &train, "--out", &p2,
        ],
        vec![
            "env",
            "render",
            "--env",
            "CartPole-v1",
            "--out",
            &g2,
            "--json",
        ],
    ] {
        let (code, out, err) = gprl(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        if args[0] == "env" {
            assert_eq!(last_json(&out)["out"], g2.as_str());
        }
    }
    let mut names: Vec<String> = std::fs::read_dir(&fresh)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["e.gif", "m.json", "p.csv"]);
    assert!(std::fs::metadata(&g2).unwrap().len() > 0);
}

#[test]
fn eval_refuses_bad_checkpoints_naming_the_file_once() {
    let run = tmp("run_dqn_ck");
    let _ = std::fs::remove_dir_all(&run);
    let r = run.display().to_string();
    let cfg = tmp("dqn_short.toml");
    let toml = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/configs/cartpole-dqn-linear.toml"
    ))
    .unwrap();
    let toml = toml
        .lines()
        .map(|l| {
            if l.starts_with("episodes =") {
                "episodes = 2".to_string()
            } else if l.starts_with("eval_episodes =") {
                "eval_episodes = 1".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&cfg, toml).unwrap();
    let (code, _, err) = gprl(&["train", "--config", &cfg.display().to_string(), "--out", &r]);
    assert_eq!(code, 0, "{err}");
    let ck = run.join("checkpoint.json");
    let file = ck.display().to_string();
    let once = |want: &str| {
        let (code, _, err) = gprl(&["eval", "--run", &r, "--episodes", "1"]);
        assert_ne!(code, 0, "{err}");
        let last = err.lines().last().unwrap_or_default();
        assert!(last.starts_with("error: ") && last.contains(want), "{err}");
        assert_eq!(last.matches(&file).count(), 1, "{last}");
        // no cause repeated: "json: X: X"
        let parts: Vec<&str> = last.split(": ").collect();
        for w in parts.windows(2) {
            assert_ne!(w[0], w[1], "{last}");
        }
    };
    // a truncated checkpoint
    let full = std::fs::read_to_string(&ck).unwrap();
    std::fs::write(&ck, &full[..full.len() / 2]).unwrap();
    once("truncated");
    std::fs::write(&ck, &full).unwrap();
    // the config changed to the random agent: the DQN checkpoint is refused, not ignored
    let c = run.join("config.toml");
    let text = std::fs::read_to_string(&c).unwrap();
    let start = text.find("[agent]").expect("an [agent] table");
    let rest = &text[start + 7..];
    let end = rest.find("\n[").map_or(text.len(), |i| start + 7 + i);
    let random = format!(
        "{}[agent]\ntype = \"random\"\n{}",
        &text[..start],
        &text[end..]
    );
    std::fs::write(&c, random).unwrap();
    once("another agent kind");
}

/// `gp fit` writes the model's own JSON with the columns as its metadata (one format, read by
/// `gprl_gp::io`), and the older `gprl-cli/gp-model/v1` files still predict, with the same
/// numbers.
#[test]
fn gp_model_files_are_the_library_format_and_old_files_still_load() {
    let train = write_csv("train_fmt.csv", 30, true);
    let m = tmp("fmt_svgp.json").display().to_string();
    let (code, _, err) = gprl(&[
        "gp",
        "fit",
        "--data",
        &train,
        "--target",
        "y",
        "--model",
        "svgp",
        "--inducing",
        "8",
        "--iters",
        "20",
        "--out",
        &m,
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&m).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["model"], "svgp");
    assert_eq!(v["metadata"]["inputs"], serde_json::json!(["a", "b"]));
    assert_eq!(v["metadata"]["target"], "y");
    assert!(v.get("format").is_none() && v.get("state").is_none());
    // the same model in the old wrapper
    let mut state = v.clone();
    state.as_object_mut().unwrap().remove("metadata");
    let legacy = serde_json::json!({
        "format": "gprl-cli/gp-model/v1",
        "model": "svgp",
        "inputs": ["a", "b"],
        "target": "y",
        "state": state,
    });
    let old = tmp("fmt_old.json");
    std::fs::write(&old, legacy.to_string()).unwrap();
    let (p_new, p_old) = (tmp("fmt_new.csv"), tmp("fmt_old.csv"));
    for (model, out) in [(m.clone(), &p_new), (old.display().to_string(), &p_old)] {
        let (code, _, err) = gprl(&[
            "gp",
            "predict",
            "--model",
            &model,
            "--data",
            &train,
            "--out",
            &out.display().to_string(),
        ]);
        assert_eq!(code, 0, "{model}: {err}");
    }
    assert_eq!(
        std::fs::read_to_string(&p_new).unwrap(),
        std::fs::read_to_string(&p_old).unwrap()
    );
    // an unknown wrapper format is named in a one-line error
    let bad = tmp("fmt_bad.json");
    std::fs::write(&bad, r#"{"format":"gprl-cli/gp-model/v7","state":{}}"#).unwrap();
    assert_one_line_error(
        &[
            "gp",
            "predict",
            "--model",
            &bad.display().to_string(),
            "--data",
            &train,
        ],
        "gprl-cli/gp-model/v7",
    );
}

/// `gprl mbrl`: a short seeded PSRL run on the pendulum swing-up writes its run folder and a JSON
/// summary with the per-episode returns and `episodes_to_solve`; bad input is one line.
#[test]
fn mbrl_pendulum_swing_up_and_its_errors() {
    let run = tmp("mbrl_pendulum");
    let r = run.display().to_string();
    let (code, out, err) = gprl(&[
        "mbrl",
        "--preset",
        "pendulum-swingup-sim2gp",
        "--episodes",
        "1",
        "--seed",
        "0",
        "--out",
        &r,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["returns"].as_array().unwrap().len(), 2, "{v}");
    assert_eq!(
        v["episodes_to_solve"], 1,
        "the pendulum swings up in one episode: {v}"
    );
    assert_eq!(v["model"], "sim2gp");
    for f in [
        "config.toml",
        "episodes.csv",
        "bands.csv",
        "run.json",
        "model.json",
        "summary.json",
    ] {
        assert!(run.join(f).exists(), "{f}");
    }
    // The same seed gives the same returns.
    let (_, out2, _) = gprl(&[
        "mbrl",
        "--preset",
        "pendulum-swingup-sim2gp",
        "--episodes",
        "1",
        "--seed",
        "0",
        "--json",
    ]);
    assert_eq!(last_json(&out2)["returns"], v["returns"]);
    // A saved model starts a new run: its first episode plans on it (no random episode) and
    // swings up at once; a model file for another plant is one line.
    let model = run.join("model.json").display().to_string();
    let (code, out3, err) = gprl(&[
        "mbrl",
        "--preset",
        "pendulum-swingup-sim2gp",
        "--init-model",
        &model,
        "--episodes",
        "1",
        "--seed",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v3 = last_json(&out3);
    assert_eq!(v3["random_episodes"], 0, "{v3}");
    assert_eq!(v3["episodes_to_solve"], 1, "{v3}");
    assert_one_line_error(
        &[
            "mbrl",
            "--preset",
            "qube-swingup-sim2gp",
            "--init-model",
            &model,
            "--episodes",
            "1",
        ],
        "model file is for",
    );
    assert_one_line_error(
        &[
            "mbrl",
            "--preset",
            "pendulum-swingup-nominal",
            "--init-model",
            &model,
            "--episodes",
            "1",
        ],
        "holds a sim2gp model",
    );
    // Errors: an existing run folder, an unknown plant, model, strategy; no plant at all.
    assert_one_line_error(
        &["mbrl", "--preset", "pendulum-swingup-sim2gp", "--out", &r],
        "--out",
    );
    assert_one_line_error(
        &["mbrl", "--env", "moon-landing", "--model", "gp"],
        "unknown plant",
    );
    assert_one_line_error(
        &["mbrl", "--env", "pendulum-swingup", "--model", "gpt"],
        "unknown model",
    );
    assert_one_line_error(
        &["mbrl", "--env", "pendulum-swingup", "--strategy", "greedy"],
        "unknown strategy",
    );
    assert_one_line_error(&["mbrl"], "--preset");
    assert_one_line_error(&["mbrl", "--preset", "no-such-preset"], "no-such-preset");
}

/// `gprl compare --suite mbrl`: a one-seed, one-episode suite writes its table, report and
/// figures; run again on the same folder it reuses the finished run.
#[test]
fn mbrl_suite_runs_and_resumes() {
    let dir = tmp("mbrl_suite");
    let d = dir.display().to_string();
    let args = [
        "compare",
        "--suite",
        "mbrl",
        "--presets",
        "pendulum-swingup-sim2gp",
        "--seeds",
        "1",
        "--episodes",
        "1",
        "--threads",
        "1",
        "--out",
        &d,
        "--json",
    ];
    let (code, out, err) = gprl(&args);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let cell = &v["report"]["cells"][0];
    assert_eq!(cell["model"], "sim2gp", "{v}");
    assert_eq!(cell["solved_within_3"], 1, "{v}");
    for f in ["mbrl.md", "report.json", "returns.png", "effective_dim.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let (code, _, err) = gprl(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("finished earlier"), "{err}");
    assert_one_line_error(
        &["compare", "--suite", "mbrl", "--env", "Pendulum-v1"],
        "--env does not apply",
    );
}
