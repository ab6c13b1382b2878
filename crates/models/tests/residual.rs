//! The residual model SIM2GP + NLM against SIM2GP alone on a plant with effects its simulator
//! lacks (Coulomb friction, an actuator dead zone), and its effective dimension.

use std::sync::Arc;

use gprl_envs::{Action, Env, Vector};
use gprl_models::sim::{Plant, Simulator};
use gprl_models::{DynamicsModel, ModelSpec, Residual, ResidualConfig, Sim2Gp, Transitions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` transitions of `plant` from uniformly random states (angles in (−π, π], rates in
/// ±`rate`) under uniformly random actions.
fn transitions(plant: &Plant, n: usize, rate: f64, seed: u64) -> Transitions {
    let mut env = plant.clone();
    let sim = plant.nominal_simulator();
    let (lo, hi) = sim.action_bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Transitions::new(sim.state_dim(), sim.action_dim());
    env.reset(Some(seed)).unwrap();
    for _ in 0..n {
        let s: Vec<f64> = (0..sim.state_dim())
            .map(|i| {
                if sim.angle_dims().contains(&i) {
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
                } else {
                    rng.random_range(-rate..rate)
                }
            })
            .collect();
        env.reset(None).unwrap();
        env.set_state(&s).unwrap();
        let a: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| rng.random_range(*l..*h))
            .collect();
        env.step(&Action::Continuous(Vector::from_slice(&a).unwrap()))
            .unwrap();
        data.push(&s, &a, &env.state()).unwrap();
    }
    data
}

fn rmse_and_coverage(model: &dyn DynamicsModel, data: &Transitions) -> (f64, f64) {
    let (n, d) = (data.len(), data.state_dim);
    let mut mean = vec![0.0; n * d];
    let mut cov = vec![0.0; n * d * d];
    model
        .predict(&data.states, &data.actions, &mut mean, &mut cov)
        .unwrap();
    let (mut se, mut inside) = (0.0, 0);
    for i in 0..n {
        for j in 0..d {
            let e = data.next[i * d + j] - mean[i * d + j];
            se += e * e;
            let sd = cov[i * d * d + j * d + j].sqrt();
            inside += (e.abs() <= 1.96 * sd) as usize;
        }
    }
    ((se / (n * d) as f64).sqrt(), inside as f64 / (n * d) as f64)
}

#[test]
fn the_residual_model_learns_what_the_simulator_lacks() {
    let plant = Plant::pendulum_swingup();
    let sim: Arc<dyn Simulator> = Arc::new(plant.nominal_simulator().clone());
    let train = transitions(&plant, 300, 8.0, 1);
    let test = transitions(&plant, 300, 8.0, 2);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut physics = Sim2Gp::new(sim.clone(), Default::default()).unwrap();
    physics.fit(&train, &mut rng).unwrap();
    let mut cfg = ResidualConfig::default();
    cfg.nlm.iterations = 600;
    let mut residual = Residual::new(sim.clone(), cfg).unwrap();
    residual.fit(&train, &mut rng).unwrap();
    let (e_phys, c_phys) = rmse_and_coverage(&physics, &test);
    let (e_res, c_res) = rmse_and_coverage(&residual, &test);
    println!("held-out RMSE: SIM2GP {e_phys:.5} (coverage {c_phys:.3}), residual {e_res:.5} (coverage {c_res:.3})");
    assert!(e_res < 0.8 * e_phys, "residual {e_res} vs SIM2GP {e_phys}");
    assert!((0.85..=1.0).contains(&c_res), "residual coverage {c_res}");
    // The factorised prior: d̃ ≤ d_θ + d_s · P.
    let d = residual.effective_dim(&train).unwrap();
    let p = residual
        .nlm()
        .features(&train.states[..2], &train.actions[..1])
        .unwrap()
        .len();
    let bound = (sim.param_names().len() + 2 * p) as f64;
    assert!(d > 0.0 && d <= bound, "d̃ {d} vs bound {bound}");
    assert!(d >= physics.effective_dim(&train).unwrap() - 1e-9);
    // A sample is one function: the same answer twice.
    let f = residual.sample(&mut rng).unwrap();
    let (mut a, mut b, mut r) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 1]);
    f.predict(&train.states[..2], &train.actions[..1], &mut a, &mut r)
        .unwrap();
    f.predict(&train.states[..2], &train.actions[..1], &mut b, &mut r)
        .unwrap();
    assert_eq!(a, b);
}

#[test]
fn every_model_spec_builds_and_bad_configs_are_refused() {
    let plant = Plant::cartpole_swingup();
    let sim: Arc<dyn Simulator> = Arc::new(plant.nominal_simulator().clone());
    for name in ModelSpec::NAMES {
        let mut spec = ModelSpec::default_for(name).unwrap();
        spec.validate().unwrap();
        let fsvi = match &mut spec {
            ModelSpec::Sim2gpNlm(ResidualConfig { fsvi: Some(f), .. }) => Some(f),
            ModelSpec::NlmFsvi(c) => Some(&mut c.fsvi),
            _ => None,
        };
        if let Some(f) = fsvi {
            // An FSVI model's measurement box (gprl mbrl sets the plant's).
            f.measurement_low = vec![-1.0, -3.0, -3.2, -10.0, -10.0];
            f.measurement_high = vec![1.0, 3.0, 3.2, 10.0, 10.0];
        }
        let m = spec.build(sim.clone()).unwrap();
        assert_eq!(m.name(), name);
        assert_eq!((m.state_dim(), m.action_dim()), (4, 1));
        let text = toml::to_string(&spec).unwrap();
        let back: ModelSpec = toml::from_str(&text).unwrap();
        assert_eq!(back, spec, "{name}: {text}");
    }
    assert!(ModelSpec::default_for("nope").is_err());
    assert!(toml::from_str::<ModelSpec>("type = \"gp\"\nno_such_key = 1").is_err());
    assert!(toml::from_str::<ModelSpec>("type = \"sim2gp\"\nmax_iterz = 1").is_err());
    let bad = ResidualConfig {
        backfit_rounds: 0,
        ..Default::default()
    };
    assert!(Residual::new(sim, bad).is_err());
}
