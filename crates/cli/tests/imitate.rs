//! `gprl imitate`: the tabular CSIL table as JSON, and the one-line refusal without --tabular.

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

#[test]
fn imitate_tabular_json_has_every_method_and_setting() {
    let (code, out, err) = gprl(&["imitate", "--tabular", "--json"]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().last().expect("no stdout");
    let v: serde_json::Value = serde_json::from_str(line).expect("last line is JSON");
    // Exactly one JSON object on stdout (the text goes to stderr under --json).
    assert_eq!(out.lines().count(), 1, "{out}");
    assert_eq!(v["experiment"], "tabular-csil");
    let methods = [
        "expert",
        "bc",
        "csil",
        "iqlearn",
        "ppil",
        "gail",
        "meirl",
        "classifier-irl",
    ];
    let settings = [
        "sparse-nominal",
        "sparse-windy",
        "dense-nominal",
        "dense-windy",
    ];
    for m in methods {
        for s in settings {
            let r = v["table"][m][s]
                .as_f64()
                .unwrap_or_else(|| panic!("table.{m}.{s}"));
            assert!(r.is_finite() && r > 0.0 && r < 1.3, "{m} {s}: {r}");
        }
    }
    assert_eq!(v["table"].as_object().unwrap().len(), methods.len());
    // The reference (nominal columns) and the differences beside it.
    for (m, sparse, dense) in [
        ("expert", 1.237, 0.266),
        ("bc", 1.237, 0.210),
        ("csil", 1.237, 0.257),
    ] {
        assert_eq!(v["reference"][m]["sparse-nominal"].as_f64(), Some(sparse));
        assert_eq!(v["reference"][m]["dense-nominal"].as_f64(), Some(dense));
        let d = v["difference"][m]["dense-nominal"].as_f64().unwrap();
        assert!(d.abs() < 5e-4, "{m}: {d}");
        let got = v["table"][m]["dense-nominal"].as_f64().unwrap();
        assert_eq!(format!("{got:.3}"), format!("{dense:.3}"), "{m}");
    }
    assert_eq!(v["config"]["seed"], 0);
    assert_eq!(v["config"]["demo_rng"], "threefry");
    assert_eq!(v["demonstrations"]["sparse"]["steps"], 1200);
}

#[test]
fn imitate_without_tabular_is_a_one_line_error() {
    let (code, out, err) = gprl(&["imitate", "--json"]);
    assert_eq!(code, 1);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(
        errors[0].contains("--tabular") && errors[0].contains("--method"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(v["error"].as_str().unwrap().contains("--tabular"));
    // An unknown generator is a usage error.
    let (code, _, err) = gprl(&["imitate", "--tabular", "--demo-rng", "mt19937"]);
    assert_eq!(code, 2, "{err}");
}
