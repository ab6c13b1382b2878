//! Numerical fingerprint of the variational models: fits a [`DeepGp`] and an [`Svgp`] on fixed,
//! seeded data for a few Adam steps and prints objectives, gradients, predictions and draws with
//! `{:?}` (full precision). Two builds that print the same text compute the same numbers, which
//! is how a refactoring that only moves code is checked:
//!
//! ```text
//! cargo run -p gprl-gp --example fingerprint > before.txt   # then again after, and diff
//! ```

use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig, DgpPrediction};
use gprl_gp::svgp::{InducingInit, Svgp, SvgpConfig};
use gprl_gp::GpModel;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn data(n: usize, d: usize, seed: u64) -> (Mat<f64>, Vec<f64>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let x: Mat<f64> = Mat::from_fn(n, d, |_, _| rng.random_range(-2.0..2.0));
    let y = (0..n)
        .map(|i| (1.5 * x[(i, 0)]).sin() + 0.3 * x[(i, d - 1)] + 0.05 * rng.random::<f64>())
        .collect();
    (x, y)
}

fn main() -> gprl_gp::Result<()> {
    let (x, y) = data(64, 2, 3);
    let xs = x.subrows(0, 5);
    let n = x.nrows();

    // deep GP: 3 layers, minibatches, S = 3 in prediction and 2 in the ELBO
    let cfg = DeepGpConfig {
        num_layers: 3,
        hidden_units: 2,
        num_inducing: 9,
        num_samples: 3,
        train_samples: Some(2),
        iters: 6,
        batch_size: 16,
        lr: 0.02,
        seed: 11,
        hidden_q_sqrt_init: 0.1,
        ..DeepGpConfig::default()
    };
    let mut dgp = DeepGp::new(&cfg, x.as_ref(), &y)?;
    let rep = dgp.fit(x.as_ref(), &y)?;
    println!("dgp fit {rep:?}");
    println!("dgp step {:?}", dgp.step(x.as_ref(), &y, n)?);
    let (e, g) = dgp.elbo_and_grad_seeded(x.as_ref(), &y, n, 5)?;
    println!("dgp elbo_seeded {e:?}");
    println!("dgp grad {g:?}");
    println!("dgp params {:?}", dgp.params());
    println!("dgp predict_f {:?}", dgp.predict_f(xs)?);
    println!("dgp predict_y {:?}", dgp.predict_y(xs)?);
    println!("dgp samples {:?}", dgp.predict_samples(xs)?);
    println!("dgp layers {:?}", dgp.predict_layers(xs)?);
    let (m, c) = dgp.predict_f_full_cov(xs)?;
    println!("dgp full_cov {m:?} {:?}", c.col_as_slice(2));
    println!("dgp lpd {:?}", dgp.log_predictive_density(xs, &y[..5])?);
    let mut rng = StdRng::seed_from_u64(21);
    println!("dgp joint {:?}", dgp.sample_joint_once(xs, &mut rng)?);
    let draws = dgp.sample_f(xs, 2, &mut rng)?;
    println!(
        "dgp sample_f {:?} {:?}",
        draws.col_as_slice(0),
        draws.col_as_slice(4)
    );
    let mut f = dgp.factor()?;
    println!("dgp predict_f_with {:?}", dgp.predict_f_with(&mut f, xs)?);
    let back = DeepGp::from_json(&dgp.to_json()?)?;
    println!("dgp json predict_f {:?}", back.predict_f(xs)?);
    let mut mp = cfg.clone();
    mp.prediction = DgpPrediction::MeanPropagation;
    mp.num_layers = 2;
    mp.batch_size = 0;
    let mut dgp2 = DeepGp::new(&mp, x.as_ref(), &y)?;
    println!("dgp2 fit {:?}", dgp2.fit(x.as_ref(), &y)?.final_elbo);
    println!("dgp2 predict_f {:?}", dgp2.predict_f(xs)?);
    println!("dgp2 elbo {:?}", dgp2.elbo_seeded(x.as_ref(), &y, n, 1)?);

    // SVGP: minibatches, then full batch, optimal q(u)
    let scfg = SvgpConfig {
        num_inducing: 12,
        iters: 8,
        batch_size: 20,
        lr: 0.03,
        seed: 4,
        inducing_init: InducingInit::Kmeans,
        ..SvgpConfig::default()
    };
    let mut svgp = Svgp::new(&scfg, x.as_ref(), &y)?;
    println!("svgp fit {:?}", svgp.fit(x.as_ref(), &y)?);
    println!("svgp step {:?}", svgp.step(x.as_ref(), &y, n)?);
    let (e, g) = svgp.elbo_and_grad(x.as_ref(), &y, n)?;
    let g = g.clone();
    println!("svgp elbo {e:?}");
    println!("svgp grad {:?}", svgp.flat_grad(&g));
    println!("svgp params {:?}", svgp.params());
    println!("svgp predict_f {:?}", svgp.predict_f(xs)?);
    println!("svgp predict_y {:?}", svgp.predict_y(xs)?);
    let (m, c) = svgp.predict_f_full_cov(xs)?;
    println!("svgp full_cov {m:?} {:?}", c.col_as_slice(1));
    println!("svgp lpd {:?}", svgp.log_predictive_density(xs, &y[..5])?);
    let mut rng = StdRng::seed_from_u64(8);
    println!(
        "svgp sample_f {:?}",
        svgp.sample_f(xs, 2, &mut rng)?.col_as_slice(3)
    );
    let back = Svgp::from_json(&svgp.to_json()?)?;
    println!("svgp json predict_f {:?}", back.predict_f(xs)?);
    svgp.set_optimal_variational(x.as_ref(), &y)?;
    println!("svgp optimal elbo {:?}", svgp.elbo(x.as_ref(), &y, n)?);
    let any = gprl_gp::io::model_from_json(&svgp.to_json()?)?;
    println!("any predict_f {:?}", any.predict_f(xs)?);
    Ok(())
}
