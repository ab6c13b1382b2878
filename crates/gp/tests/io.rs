//! Model files (`gprl_gp::io`): the model's own JSON with optional column names, dispatch on
//! the `"model"` tag for every kind, the CLI's older `gprl-cli/gp-model/v1` files, and typed
//! errors that name the file.

use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::exact::{ExactGp, ExactGpSpec};
use gprl_gp::io::{
    load_model, load_model_with_metadata, model_from_json, model_from_json_with_metadata,
    model_to_json, save_model, saved_model_kind, ModelMetadata,
};
use gprl_gp::svgp::{Svgp, SvgpConfig};
use gprl_gp::{GpError, GpModel};

fn data() -> (Mat<f64>, Vec<f64>) {
    let x = Mat::from_fn(24, 2, |i, j| ((i * (j + 2)) % 7) as f64 / 3.0 - 1.0);
    let y = (0..24)
        .map(|i| (x[(i, 0)] * 2.0).sin() + x[(i, 1)])
        .collect();
    (x, y)
}

fn models() -> Vec<Box<dyn GpModel>> {
    let (x, y) = data();
    let exact = ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(2, 0.1)).unwrap();
    let mut svgp = Svgp::new(
        &SvgpConfig {
            num_inducing: 6,
            iters: 5,
            ..SvgpConfig::default()
        },
        x.as_ref(),
        &y,
    )
    .unwrap();
    svgp.fit(x.as_ref(), &y).unwrap();
    let mut dgp = DeepGp::new(
        &DeepGpConfig {
            num_layers: 2,
            hidden_units: 2,
            num_inducing: 5,
            num_samples: 2,
            iters: 3,
            ..DeepGpConfig::default()
        },
        x.as_ref(),
        &y,
    )
    .unwrap();
    dgp.fit(x.as_ref(), &y).unwrap();
    vec![Box::new(exact), Box::new(svgp), Box::new(dgp)]
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("gprl-io-{}-{name}", std::process::id()))
}

#[test]
fn every_kind_round_trips_with_and_without_metadata() {
    let (x, _) = data();
    let meta = ModelMetadata {
        inputs: vec!["a".into(), "b".into()],
        target: Some("y".into()),
    };
    for gp in models() {
        let kind = gp.kind();
        // without metadata: the model's own JSON
        let plain = model_to_json(gp.as_ref(), None).unwrap();
        assert_eq!(plain, gp.to_json().unwrap());
        assert_eq!(saved_model_kind(&plain).unwrap(), kind);
        let back = model_from_json_with_metadata(&plain).unwrap();
        assert_eq!(back.metadata, None);
        assert_eq!(back.model.params(), gp.params(), "{kind}");
        // with metadata: the same model, and the columns
        let path = tmp(&format!("{kind}.json"));
        save_model(&path, gp.as_ref(), Some(&meta)).unwrap();
        let saved = load_model_with_metadata(&path).unwrap();
        assert_eq!(saved.metadata.as_ref(), Some(&meta), "{kind}");
        assert_eq!(saved.model.kind(), kind);
        assert_eq!(saved.model.params(), gp.params(), "{kind}");
        assert_eq!(
            saved.model.predict_y(x.as_ref()).unwrap(),
            gp.predict_y(x.as_ref()).unwrap(),
            "{kind}"
        );
        assert_eq!(saved.model.hyperparameters(), gp.hyperparameters());
        // the model's own loader reads the file with metadata too
        let text = std::fs::read_to_string(&path).unwrap();
        match kind {
            "exact" => assert_eq!(ExactGp::from_json(&text).unwrap().params(), gp.params()),
            "svgp" => assert_eq!(Svgp::load(&path).unwrap().params(), gp.params()),
            _ => assert_eq!(DeepGp::load(&path).unwrap().params(), gp.params()),
        }
        assert_eq!(load_model(&path).unwrap().params(), gp.params());
        std::fs::remove_file(&path).ok();
    }
}

#[test]
fn legacy_cli_files_still_load() {
    let (x, _) = data();
    for gp in models() {
        let legacy = format!(
            r#"{{"format":"gprl-cli/gp-model/v1","model":"{}","inputs":["a","b"],"target":"y","state":{}}}"#,
            gp.kind(),
            gp.to_json().unwrap()
        );
        assert_eq!(saved_model_kind(&legacy).unwrap(), gp.kind());
        let saved = model_from_json_with_metadata(&legacy).unwrap();
        assert_eq!(
            saved.metadata,
            Some(ModelMetadata {
                inputs: vec!["a".into(), "b".into()],
                target: Some("y".into()),
            })
        );
        assert_eq!(
            saved.model.predict_f(x.as_ref()).unwrap(),
            gp.predict_f(x.as_ref()).unwrap()
        );
    }
}

#[test]
fn bad_files_are_typed_errors_naming_the_file() {
    let unknown = r#"{"format":"gprl-cli/gp-model/v9","state":{}}"#;
    match model_from_json(unknown) {
        Err(GpError::Serde(m)) => assert!(m.contains("gprl-cli/gp-model/v9"), "{m}"),
        other => panic!("{:?}", other.map(|m| m.kind())),
    }
    assert!(matches!(
        model_from_json(r#"{"model":"nope"}"#),
        Err(GpError::Serde(_))
    ));
    assert!(matches!(model_from_json("[1, 2]"), Err(GpError::Serde(_))));
    assert!(matches!(
        model_from_json(r#"{"model":"svgp","metadata":{"inputs":"a"}}"#),
        Err(GpError::Serde(_))
    ));
    let path = tmp("not-json.csv");
    std::fs::write(&path, "a,b,y\n1,2,3\n").unwrap();
    match load_model(&path) {
        Err(GpError::Serde(m)) => {
            assert!(
                m.contains("not-json.csv") && m.contains("not a gprl model file"),
                "{m}"
            )
        }
        other => panic!("{:?}", other.map(|m| m.kind())),
    }
    std::fs::remove_file(&path).ok();
    match load_model("/nonexistent/model.json") {
        Err(GpError::Io(m)) => assert!(m.contains("/nonexistent/model.json"), "{m}"),
        other => panic!("{:?}", other.map(|m| m.kind())),
    }
    // a directory is not a model file
    assert!(matches!(
        load_model(std::env::temp_dir()),
        Err(GpError::Io(_))
    ));
}
