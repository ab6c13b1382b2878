//! Initialisers, serde of mixed networks, and typed errors on wrong input.

use gprl_nn::{Activation, Cache, Init, LayerSpec, Mlp, NnError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn weight(net: &Mlp<f64>, l: usize) -> Vec<f64> {
    let (w, _) = net.layer_ranges(l).unwrap();
    net.params[w].to_vec()
}

/// Orthogonal init: `W Wᵀ = gain² I` (wide) or `Wᵀ W = gain² I` (tall); bias zero.
#[test]
fn orthogonal_init_is_orthogonal() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (fi, fo) in [(6usize, 4usize), (4, 6), (5, 5)] {
        let gain = 1.7;
        let net: Mlp<f64> = Mlp::from_specs(
            fi,
            &[LayerSpec::new(fo, Activation::Identity).with_init(Init::Orthogonal { gain })],
            &mut rng,
        )
        .unwrap();
        let w = weight(&net, 0); // [fi, fo]
        let k = fi.min(fo);
        // Gram matrix over the smaller dimension.
        for a in 0..k {
            for b in 0..k {
                let d: f64 = if fo <= fi {
                    (0..fi).map(|i| w[i * fo + a] * w[i * fo + b]).sum()
                } else {
                    (0..fo).map(|o| w[a * fo + o] * w[b * fo + o]).sum()
                };
                let want = if a == b { gain * gain } else { 0.0 };
                assert!((d - want).abs() < 1e-10, "({fi},{fo}) [{a},{b}] = {d}");
            }
        }
        let (_, b) = net.layer_ranges(0).unwrap();
        assert!(net.params[b].iter().all(|v| *v == 0.0));
    }
}

#[test]
fn init_scales() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (fi, fo) = (200usize, 300usize);
    let var = |init: Init, rng: &mut ChaCha8Rng| {
        let net: Mlp<f64> = Mlp::from_specs(
            fi,
            &[LayerSpec::new(fo, Activation::Relu).with_init(init)],
            rng,
        )
        .unwrap();
        let w = weight(&net, 0);
        (w.iter().map(|v| v * v).sum::<f64>() / w.len() as f64, w)
    };
    let (v, w) = var(Init::XAVIER_UNIFORM, &mut rng);
    let bound = (6.0 / (fi + fo) as f64).sqrt();
    assert!(w.iter().all(|x| x.abs() <= bound));
    assert!(
        (v / (bound * bound / 3.0) - 1.0).abs() < 0.05,
        "xavier var {v}"
    );
    let (v, w) = var(Init::LECUN_NORMAL, &mut rng);
    assert!((v * fi as f64 - 1.0).abs() < 0.05, "lecun var {v}");
    let lim = 2.0 / 0.879_625_661_034_239_8 / (fi as f64).sqrt();
    assert!(w.iter().all(|x| x.abs() <= lim + 1e-12));
    let (v, _) = var(Init::HE_NORMAL, &mut rng);
    assert!((v * fi as f64 / 2.0 - 1.0).abs() < 0.05, "he var {v}");
    let (v, _) = var(Init::LECUN_UNIFORM, &mut rng);
    assert!((v * fi as f64 - 1.0).abs() < 0.05, "lecun uniform var {v}");
    let (v, _) = var(Init::Zeros, &mut rng);
    assert_eq!(v, 0.0);
    let (v, w) = var(Init::TorchDefault, &mut rng);
    assert!(w.iter().all(|x| x.abs() <= 1.0 / (fi as f64).sqrt()));
    assert!((v * 3.0 * fi as f64 - 1.0).abs() < 0.05, "torch var {v}");
}

/// A mixed network round-trips through JSON and keeps computing the same outputs.
#[test]
fn mixed_network_serde_round_trip() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let net: Mlp<f32> = Mlp::from_specs(
        3,
        &[
            LayerSpec::new(8, Activation::ELU).with_layer_norm(),
            LayerSpec::new(4, Activation::Tanh),
            LayerSpec::new(2, Activation::Relu),
        ],
        &mut rng,
    )
    .unwrap();
    let json = serde_json::to_string(&net).unwrap();
    assert!(json.contains("layer_norm") && json.contains("elu") && json.contains("tanh"));
    let back: Mlp<f32> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, net);
    let x = [0.3f32, -0.1, 0.9];
    assert_eq!(back.predict_one(&x).unwrap(), net.predict_one(&x).unwrap());
    let mut cache = Cache::default();
    let y = net.forward(&x, 1, &mut cache).unwrap().to_vec();
    let p = net.predict_one(&x).unwrap();
    for (a, b) in y.iter().zip(&p) {
        assert!((a - b).abs() < 1e-5);
    }
    // A corrupt file (too few parameters) is an error, not a panic later.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["params"].as_array_mut().unwrap().truncate(5);
    assert!(serde_json::from_value::<Mlp<f32>>(v).is_err());
}

#[test]
fn wrong_shapes_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    assert!(Mlp::<f32>::new(3, &[0], 2, &mut rng).is_err());
    assert!(Mlp::<f32>::new(0, &[4], 2, &mut rng).is_err());
    assert!(Mlp::<f32>::from_specs(3, &[], &mut rng).is_err());
    assert!(Mlp::<f32>::from_specs(
        3,
        &[LayerSpec::new(2, Activation::Elu { alpha: -1.0 })],
        &mut rng
    )
    .is_err());
    let mut net: Mlp<f32> = Mlp::new(3, &[4], 2, &mut rng).unwrap();
    let mut cache = Cache::default();
    let mut g = vec![0.0; net.num_params()];
    assert_eq!(
        net.backward(&mut cache, &[0.0; 2], &mut g),
        Err(NnError::NoForward)
    );
    assert!(matches!(
        net.forward(&[0.0; 5], 2, &mut cache),
        Err(NnError::ShapeMismatch { .. })
    ));
    net.forward(&[0.0; 6], 2, &mut cache).unwrap();
    assert!(net.backward(&mut cache, &[0.0; 3], &mut g).is_err());
    assert!(net.backward(&mut cache, &[0.0; 4], &mut g[1..]).is_err());
    let mut gx = vec![0.0; 5];
    assert!(net.input_gradient(&mut cache, &[0.0; 4], &mut gx).is_err());
    assert!(net
        .penalty_backward(&mut cache, &[0.0; 4], &[0.0; 5], &mut g)
        .is_err());
    assert!(net.predict_one(&[0.0; 2]).is_err());
    net.params.pop();
    assert!(net.predict_one(&[0.0; 3]).is_err());
    assert!(net.forward(&[0.0; 6], 2, &mut cache).is_err());
}

/// A backward pass on selected rows of a forward pass equals those rows of the full one
/// (LayerNorm included), and a row outside the batch is an error.
#[test]
fn selected_rows_backprop_as_if_run_alone() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let net: Mlp<f64> = Mlp::from_specs(
        3,
        &[
            LayerSpec::new(6, Activation::ELU).with_layer_norm(),
            LayerSpec::new(5, Activation::Relu),
            LayerSpec::new(2, Activation::Identity),
        ],
        &mut rng,
    )
    .unwrap();
    let x: Vec<f64> = (0..7 * 3).map(|i| (i as f64 * 0.7).sin()).collect();
    let c: Vec<f64> = (0..7 * 2).map(|i| (i as f64 * 0.3).cos()).collect();
    let mut full = Cache::default();
    net.forward(&x, 7, &mut full).unwrap();
    let mut gx = vec![0.0; 21];
    net.input_gradient(&mut full, &c, &mut gx).unwrap();
    let rows = [5usize, 1, 1, 6];
    let mut sub = Cache::default();
    full.select_rows(&rows, &mut sub).unwrap();
    assert_eq!(sub.batch(), 4);
    let cs: Vec<f64> = rows
        .iter()
        .flat_map(|&r| c[r * 2..r * 2 + 2].to_vec())
        .collect();
    let mut gs = vec![0.0; 12];
    net.input_gradient(&mut sub, &cs, &mut gs).unwrap();
    for (k, &r) in rows.iter().enumerate() {
        for j in 0..3 {
            assert!((gs[k * 3 + j] - gx[r * 3 + j]).abs() < 1e-12, "row {r}");
        }
    }
    assert!(full.select_rows(&[7], &mut sub).is_err());
}
