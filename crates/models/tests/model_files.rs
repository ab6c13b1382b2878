//! Model files (`gprl_models::file`): every model of `ModelSpec`, fitted on transitions of the
//! pendulum plant, written and read back, predicts, samples and measures `d̃` bit for bit as the
//! original; a file for another plant, an existing output file, a corrupted or foreign document
//! are typed errors.

use std::sync::Arc;

use gprl_models::file::{load_model, save_model, ModelFile};
use gprl_models::sim::{Plant, Simulator};
use gprl_models::spec::ModelSpec;
use gprl_models::{DynamicsModel, ModelError, Transitions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn sim_of(plant: &Plant) -> Arc<dyn Simulator> {
    Arc::new(plant.nominal_simulator().clone())
}

/// Transitions of the "real" pendulum (true parameters) from random states and actions.
fn data(plant: &Plant, n: usize, seed: u64) -> Transitions {
    let real = plant.true_simulator();
    let (low, high) = real.action_bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Transitions::new(real.state_dim(), real.action_dim());
    let mut next = vec![0.0; real.state_dim()];
    for _ in 0..n {
        let s = [rng.random_range(-3.0..3.0), rng.random_range(-4.0..4.0)];
        let a: Vec<f64> = low
            .iter()
            .zip(&high)
            .map(|(l, h)| rng.random_range(*l..*h))
            .collect();
        real.step(real.params(), &s, &a, &mut next).unwrap();
        t.push(&s, &a, &next).unwrap();
    }
    t
}

/// Every model type, with short fits.
fn specs() -> Vec<ModelSpec> {
    let toml = [
        "type = \"sim2gp\"",
        "type = \"sim2gp-nlm\"\nbackfit_rounds = 1\nvalidation_fraction = 0.0\n[nlm]\nhidden = [16]\niterations = 30",
        "type = \"sim2gp-nlm\"\nbackfit_rounds = 1\nvalidation_fraction = 0.0\n[nlm]\nhidden = [16]\niterations = 30\n[fsvi]\nmeasurement_low = [-3.0, -4.0, -2.0]\nmeasurement_high = [3.0, 4.0, 2.0]",
        "type = \"nlm\"\nhidden = [16]\niterations = 30",
        "type = \"nlm-fsvi\"\n[nlm]\nhidden = [16]\niterations = 30\n[fsvi]\nmeasurement_low = [-3.0, -4.0, -2.0]\nmeasurement_high = [3.0, 4.0, 2.0]",
        "type = \"nlm-fsvi\"\nprior = \"se\"\n[nlm]\nhidden = [16]\niterations = 30\n[fsvi]\nmeasurement_low = [-3.0, -4.0, -2.0]\nmeasurement_high = [3.0, 4.0, 2.0]",
        "type = \"gp\"\nnum_features = 64",
        "type = \"ensemble\"\nhidden = [16]\nepochs = 5",
        "type = \"nominal\"",
    ];
    toml.iter()
        .map(|t| toml::from_str(t).unwrap_or_else(|e| panic!("{t}: {e}")))
        .collect()
}

fn predict(m: &dyn DynamicsModel, test: &Transitions) -> (Vec<f64>, Vec<f64>) {
    let (k, ds) = (test.len(), test.state_dim);
    let mut mean = vec![0.0; k * ds];
    let mut cov = vec![0.0; k * ds * ds];
    m.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    (mean, cov)
}

fn sample_path(m: &dyn DynamicsModel, seed: u64, test: &Transitions) -> Vec<f64> {
    let f = m.sample(&mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
    let mut next = vec![0.0; test.len() * test.state_dim];
    let mut rewards = vec![0.0; test.len()];
    f.predict(&test.states, &test.actions, &mut next, &mut rewards)
        .unwrap();
    next
}

fn tmp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gprl-model-files-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_model_round_trips_bit_for_bit() {
    let plant = Plant::pendulum_swingup();
    let sim = sim_of(&plant);
    let train = data(&plant, 60, 1);
    let test = data(&plant, 15, 2);
    let dir = tmp_dir("round-trip");
    for (i, spec) in specs().into_iter().enumerate() {
        let mut model = spec.build(sim.clone()).unwrap();
        model
            .fit(&train, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        let path = dir.join(format!("{i}-{}.json", spec.name()));
        save_model(&path, &spec, model.as_ref(), sim.as_ref()).unwrap();
        let (back_spec, back) = load_model(&path, sim.clone()).unwrap();
        assert_eq!(back_spec, spec);
        assert_eq!(back.name(), spec.name());
        assert_eq!(
            predict(back.as_ref(), &test),
            predict(model.as_ref(), &test),
            "{}",
            spec.name()
        );
        assert_eq!(
            sample_path(back.as_ref(), 3, &test),
            sample_path(model.as_ref(), 3, &test),
            "{}",
            spec.name()
        );
        assert_eq!(
            back.effective_dim(&train).unwrap().to_bits(),
            model.effective_dim(&train).unwrap().to_bits(),
            "{}",
            spec.name()
        );
        assert_eq!(back.noise_var(), model.noise_var(), "{}", spec.name());
        // The reloaded model writes the same file again.
        let again = ModelFile::of(&spec, back.as_ref(), sim.as_ref()).unwrap();
        assert_eq!(
            again.to_json().unwrap(),
            std::fs::read_to_string(&path).unwrap(),
            "{}",
            spec.name()
        );
        // An existing file is never replaced.
        match save_model(&path, &spec, model.as_ref(), sim.as_ref()) {
            Err(ModelError::Io { source, .. }) => {
                assert_eq!(source.kind(), std::io::ErrorKind::AlreadyExists)
            }
            r => panic!("expected an Io error, got {r:?}"),
        }
    }
    // Unfitted models save and load too (as unfitted).
    for spec in specs() {
        let model = spec.build(sim.clone()).unwrap();
        let text = ModelFile::of(&spec, model.as_ref(), sim.as_ref())
            .unwrap()
            .to_json()
            .unwrap();
        let back = ModelFile::from_json(&text)
            .unwrap()
            .build(sim.clone())
            .unwrap();
        if spec.name() != "nominal" {
            assert!(back
                .predict(&test.states, &test.actions, &mut [0.0; 30], &mut [0.0; 60])
                .is_err());
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_fsvi_residual_needs_its_measurement_box() {
    let sim = sim_of(&Plant::pendulum_swingup());
    let spec = ModelSpec::default_for("sim2gp-fsvi").unwrap();
    assert_eq!(spec.name(), "sim2gp-fsvi");
    spec.validate().unwrap();
    let e = spec.build(sim.clone()).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("measurement"), "{e}");
    let wrong: ModelSpec = toml::from_str(
        "type = \"sim2gp-nlm\"\n[fsvi]\nmeasurement_low = [0.0]\nmeasurement_high = [1.0]",
    )
    .unwrap();
    assert!(wrong.build(sim).is_err(), "a box of the wrong size");
}

#[test]
fn a_file_for_another_plant_or_a_damaged_file_is_a_typed_error() {
    let plant = Plant::pendulum_swingup();
    let sim = sim_of(&plant);
    let train = data(&plant, 40, 4);
    let dir = tmp_dir("errors");
    let cartpole = sim_of(&Plant::cartpole_swingup());
    for (i, spec) in specs().into_iter().enumerate() {
        let mut model = spec.build(sim.clone()).unwrap();
        model
            .fit(&train, &mut ChaCha8Rng::seed_from_u64(1))
            .unwrap();
        let path = dir.join(format!("{i}-{}.json", spec.name()));
        save_model(&path, &spec, model.as_ref(), sim.as_ref()).unwrap();
        match load_model(&path, cartpole.clone()) {
            Err(ModelError::WrongEnvironment { expected, found }) => {
                assert!(expected.contains(cartpole.name()), "{expected}");
                assert!(found.contains(sim.name()), "{found}");
            }
            r => panic!(
                "{}: expected WrongEnvironment, got {:?}",
                spec.name(),
                r.map(|_| ())
            ),
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        // An unknown key.
        let mut extra = v.clone();
        extra["surprise"] = serde_json::json!(1);
        assert!(
            ModelFile::from_json(&extra.to_string()).is_err(),
            "{}",
            spec.name()
        );
        // A truncated state vector somewhere inside a fitted model.
        if truncate_first_long_array(&mut v["state"]) {
            let r = ModelFile::from_json(&v.to_string()).and_then(|f| f.build(sim.clone()));
            assert!(
                r.is_err(),
                "{}: a truncated array was accepted",
                spec.name()
            );
        }
    }
    assert!(matches!(
        ModelFile::from_json("{\"format\": \"gprl-demos\"}"),
        Err(ModelError::InvalidConfig {
            field: "format",
            ..
        })
    ));
    assert!(matches!(
        ModelFile::from_json("not json"),
        Err(ModelError::Json(_))
    ));
    assert!(matches!(
        load_model(&dir.join("missing.json"), sim.clone()),
        Err(ModelError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// Drop the last element of the first array of numbers longer than 2 (depth-first); whether
/// one was found.
fn truncate_first_long_array(v: &mut serde_json::Value) -> bool {
    match v {
        serde_json::Value::Array(a) if a.len() > 2 && a.iter().all(|x| x.is_number()) => {
            a.pop();
            true
        }
        serde_json::Value::Array(a) => a.iter_mut().any(truncate_first_long_array),
        serde_json::Value::Object(o) => o.values_mut().any(truncate_first_long_array),
        _ => false,
    }
}
