//! The f32 network of this crate reproduces the former `gprl_rl::nn` (kept verbatim in
//! `tests/legacy/mod.rs`) bit for bit: initialisation, forward, backward, `predict_one`,
//! smooth-L1, gradient clipping, Adam, and the serde JSON of `Mlp` and `Adam`.
mod legacy;

use gprl_nn as nn;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn dqn_training_loop_is_bit_identical() {
    for (arch, batch) in [
        (vec![64usize, 64], 32usize),
        (vec![256, 256], 64),
        (vec![], 7),
        (vec![5], 1),
    ] {
        let (inp, out) = (4, 3);
        let mut r1 = ChaCha8Rng::seed_from_u64(11);
        let mut r2 = ChaCha8Rng::seed_from_u64(11);
        let mut old = legacy::Mlp::new(inp, &arch, out, &mut r1);
        let mut new: nn::Mlp = nn::Mlp::new(inp, &arch, out, &mut r2).unwrap();
        assert_eq!(bits(&old.params), bits(&new.params), "init {arch:?}");
        // Identical JSON (saved DQN runs stay loadable, and new saves are unchanged).
        let jo = serde_json::to_string(&old).unwrap();
        let jn = serde_json::to_string(&new).unwrap();
        assert_eq!(jo, jn);
        let back: nn::Mlp = serde_json::from_str(&jo).unwrap();
        assert_eq!(back, new);
        let mut ao = legacy::Adam::new(old.num_params(), 2.3e-3);
        let mut an = nn::Adam::new(new.num_params(), 2.3e-3f32);
        let (mut co, mut cn) = (legacy::Cache::default(), nn::Cache::default());
        let mut go = vec![0.0f32; old.num_params()];
        let mut gn = vec![0.0f32; new.num_params()];
        for step in 0..60 {
            let x: Vec<f32> = (0..batch * inp)
                .map(|_| r1.random_range(-2.0..2.0))
                .collect();
            let y: Vec<f32> = (0..batch).map(|_| r1.random_range(-1.0..3.0)).collect();
            let acts: Vec<usize> = (0..batch).map(|_| r1.random_range(0..out)).collect();
            let oo = old.forward(&x, batch, &mut co).to_vec();
            let on = new.forward(&x, batch, &mut cn).unwrap().to_vec();
            assert_eq!(bits(&oo), bits(&on), "forward {arch:?} step {step}");
            let pred: Vec<f32> = (0..batch).map(|i| oo[i * out + acts[i]]).collect();
            let (mut gpo, mut gpn) = (vec![0.0; batch], vec![0.0; batch]);
            let lo = legacy::smooth_l1(&pred, &y, &mut gpo);
            let ln = nn::smooth_l1(&pred, &y, &mut gpn).unwrap();
            assert_eq!(lo.to_bits(), ln.to_bits());
            assert_eq!(bits(&gpo), bits(&gpn));
            let mut gout = vec![0.0f32; batch * out];
            for i in 0..batch {
                gout[i * out + acts[i]] = gpo[i];
            }
            old.backward(&mut co, &gout, &mut go);
            new.backward(&mut cn, &gout, &mut gn).unwrap();
            assert_eq!(bits(&go), bits(&gn), "backward {arch:?} step {step}");
            // a large clip on odd steps so both branches run
            let clip = if step % 2 == 0 { 10.0 } else { 1e-3 };
            let no = legacy::clip_grad_norm(&mut go, clip);
            let nn_ = nn::clip_grad_norm(&mut gn, clip);
            assert_eq!(no.to_bits(), nn_.to_bits());
            assert_eq!(bits(&go), bits(&gn));
            ao.step(&mut old.params, &go);
            an.step(&mut new.params, &gn).unwrap();
            assert_eq!(bits(&old.params), bits(&new.params), "adam {arch:?} {step}");
            let x1 = &x[..inp];
            assert_eq!(
                bits(&old.predict_one(x1)),
                bits(&new.predict_one(x1).unwrap())
            );
        }
        assert_eq!(
            serde_json::to_string(&ao).unwrap(),
            serde_json::to_string(&an).unwrap()
        );
        assert_eq!(
            serde_json::to_string(&old).unwrap(),
            serde_json::to_string(&new).unwrap()
        );
    }
}
