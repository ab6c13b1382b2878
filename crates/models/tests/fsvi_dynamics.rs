//! The standalone FSVI dynamics model (`nlm-fsvi`): the SIM2GP function prior is the
//! linearisation of the simulator's parameter prior (Monte Carlo over θ at a small prior
//! scale), the model fits the pendulum plant with either prior, and its bad configurations are
//! typed errors.

use std::sync::Arc;

use gprl_models::nlm::{FsviPriorKind, FunctionPrior, NlmFsviConfig, Sim2GpFunctionPrior};
use gprl_models::sim::{Plant, Simulator};
use gprl_models::sim2gp::{ParamPrior, PriorScale, Sim2GpConfig};
use gprl_models::spec::ModelSpec;
use gprl_models::{DynamicsModel, Encoding, Transitions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

fn sim() -> Arc<dyn Simulator> {
    Arc::new(Plant::pendulum_swingup().nominal_simulator().clone())
}

#[test]
fn the_sim2gp_function_prior_is_the_linearised_parameter_prior() {
    let sim = sim();
    let cfg = Sim2GpConfig {
        prior_scale: PriorScale::Relative(0.01),
        ..Sim2GpConfig::default()
    };
    let f = Sim2GpFunctionPrior::new(sim.clone(), &cfg, 1.0).unwrap();
    let x = [0.3, -1.0, 0.7, 2.5, 1.2, -0.4, -2.0, 0.5, 1.9];
    let m = 3;
    let prior = ParamPrior::new(sim.as_ref(), &cfg).unwrap();
    let enc = Encoding::new(2, 1, sim.angle_dims()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let draws = 4000;
    for out in 0..2 {
        let (mean, cov) = f.at(out, &x, m).unwrap();
        // Monte Carlo: φ ~ N(φ₀, P₀⁻¹), Δ(x; θ(φ)).
        let mut samples = vec![vec![0.0; m]; draws];
        let (mut next, mut delta) = ([0.0; 2], [0.0; 2]);
        for smp in samples.iter_mut() {
            let phi: Vec<f64> = prior
                .mean
                .iter()
                .zip(&prior.precision)
                .map(|(mu, p)| mu + rng.sample::<f64, _>(StandardNormal) / p.sqrt())
                .collect();
            let theta = prior.theta(&phi);
            for (i, r) in x.chunks_exact(3).enumerate() {
                sim.step(&theta, &r[..2], &r[2..], &mut next).unwrap();
                enc.delta(&r[..2], &next, &mut delta);
                smp[i] = delta[out];
            }
        }
        for a in 0..m {
            let mc_mean = samples.iter().map(|s| s[a]).sum::<f64>() / draws as f64;
            for b in 0..m {
                let mb = samples.iter().map(|s| s[b]).sum::<f64>() / draws as f64;
                let mc = samples
                    .iter()
                    .map(|s| (s[a] - mc_mean) * (s[b] - mb))
                    .sum::<f64>()
                    / (draws - 1) as f64;
                let scale = (cov[a * m + a] * cov[b * m + b]).sqrt().max(1e-300);
                assert!(
                    (mc - cov[a * m + b]).abs() <= 0.1 * scale,
                    "output {out} ({a}, {b}): Monte Carlo {mc} against {}",
                    cov[a * m + b]
                );
            }
            let sd = cov[a * m + a].sqrt();
            assert!(
                (mc_mean - mean[a]).abs() <= 0.1 * sd + 1e-12,
                "{mc_mean} vs {}",
                mean[a]
            );
        }
    }
    // A flat prior direction makes the function prior improper: refused.
    let flat = Sim2GpConfig {
        prior_scale: PriorScale::Precision(vec![0.0, 1.0, 1.0, 1.0]),
        ..Sim2GpConfig::default()
    };
    assert!(Sim2GpFunctionPrior::new(sim, &flat, 1.0).is_err());
}

fn data(n: usize, seed: u64) -> Transitions {
    let plant = Plant::pendulum_swingup();
    let real = plant.true_simulator();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Transitions::new(2, 1);
    let mut next = [0.0; 2];
    for _ in 0..n {
        let s = [rng.random_range(-3.0..3.0), rng.random_range(-6.0..6.0)];
        let a = [rng.random_range(-2.0..2.0)];
        real.step(real.params(), &s, &a, &mut next).unwrap();
        t.push(&s, &a, &next).unwrap();
    }
    t
}

fn config(prior: FsviPriorKind) -> NlmFsviConfig {
    let mut c = NlmFsviConfig {
        prior,
        ..NlmFsviConfig::default()
    };
    c.nlm.hidden = vec![32];
    c.nlm.iterations = 300;
    c.nlm.lr = 5e-3;
    c.fsvi.measurement_low = vec![-3.2, -8.0, -2.0];
    c.fsvi.measurement_high = vec![3.2, 8.0, 2.0];
    c
}

/// One-step RMSE and 95 % coverage on `test`.
fn score(m: &dyn DynamicsModel, test: &Transitions) -> (f64, f64) {
    let k = test.len();
    let (mut mean, mut cov) = (vec![0.0; 2 * k], vec![0.0; 4 * k]);
    m.predict(&test.states, &test.actions, &mut mean, &mut cov)
        .unwrap();
    let (mut se, mut inside) = (0.0, 0);
    for i in 0..k {
        for o in 0..2 {
            let e = mean[2 * i + o] - test.next[2 * i + o];
            se += e * e;
            inside += usize::from(e.abs() <= 1.96 * cov[4 * i + 3 * o].sqrt());
        }
    }
    ((se / (2 * k) as f64).sqrt(), inside as f64 / (2 * k) as f64)
}

#[test]
fn nlm_fsvi_fits_the_pendulum_with_either_prior() {
    let (train, test) = (data(150, 1), data(100, 2));
    let sim = sim();
    for prior in [FsviPriorKind::Sim2gp, FsviPriorKind::Se] {
        let spec = ModelSpec::NlmFsvi(config(prior));
        let mut m = spec.build(sim.clone()).unwrap();
        assert_eq!(m.name(), "nlm-fsvi");
        m.fit(&train, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        let (rmse, cov) = score(m.as_ref(), &test);
        // Δ spans about ±0.5 here; a useless model is ~0.3 off.
        assert!(rmse < 0.1, "{prior:?}: RMSE {rmse}");
        assert!(cov > 0.7, "{prior:?}: coverage {cov}");
        let d = m.effective_dim(&train).unwrap();
        assert!(d > 0.0 && d.is_finite(), "{d}");
    }
}

#[test]
fn nlm_fsvi_bad_configs_are_refused() {
    let sim = sim();
    // No measurement box: gprl mbrl sets the plant's, a bare build refuses.
    let bare = ModelSpec::default_for("nlm-fsvi").unwrap();
    bare.validate().unwrap();
    let e = bare.build(sim.clone()).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("measurement"), "{e}");
    // A box of the wrong size.
    let mut c = config(FsviPriorKind::Se);
    c.fsvi.measurement_low = vec![0.0];
    c.fsvi.measurement_high = vec![1.0];
    assert!(ModelSpec::NlmFsvi(c).build(sim.clone()).is_err());
    // Unknown keys and prior kinds.
    assert!(toml::from_str::<ModelSpec>("type = \"nlm-fsvi\"\nprior = \"laplace\"").is_err());
    assert!(toml::from_str::<ModelSpec>("type = \"nlm-fsvi\"\npriors = \"se\"").is_err());
    let mut c = config(FsviPriorKind::Se);
    c.fsvi.variance_scale = -1.0;
    assert!(ModelSpec::NlmFsvi(c).validate().is_err());
}
