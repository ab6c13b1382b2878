//! SB3 parity of the SAC update: fixed weights, fixed minibatches and fixed injected noise,
//! against Stable-Baselines3's own `SAC.train` (fixture `fixtures/sac_parity.json`, made by
//! `tools/sac_parity_fixture.py`). Checked: the logged losses and α of every training call and
//! every weight after it (actor, critics, target critics, log α), for the squashed Gaussian
//! with learned and fixed α (1-d and 2-d actions, `target_update_interval` 2) and for gSDE.

use gprl_envs::Space;
use gprl_nn::Mlp;
use gprl_rl::buffer::ContinuousBatch;
use gprl_rl::sac::{EntCoef, Sac, SacConfig, Schedule, StepNoise};
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/sac_parity.json");

fn f32s(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().flat_map(f32s).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap() as f32],
        other => panic!("not numbers: {other}"),
    }
}

/// PyTorch `weight [out, in]` → gprl's `[in, out]`.
fn transpose(w: &Value) -> (Vec<f32>, usize, usize) {
    let rows = w.as_array().unwrap();
    let (o, i) = (rows.len(), rows[0].as_array().unwrap().len());
    let flat = f32s(w);
    let mut t = vec![0.0; o * i];
    for r in 0..o {
        for c in 0..i {
            t[c * o + r] = flat[r * i + c];
        }
    }
    (t, i, o)
}

/// The layers `[{weight, bias}, ...]` of a PyTorch MLP as gprl parameters of `net`'s layout.
fn mlp_params(net: &Mlp, layers: &[Value]) -> Vec<f32> {
    assert_eq!(net.num_layers(), layers.len());
    let mut p = vec![0.0; net.num_params()];
    for (l, layer) in layers.iter().enumerate() {
        let (w, _, _) = transpose(&layer["weight"]);
        let b = f32s(&layer["bias"]);
        let (wr, br) = net.layer_ranges(l).unwrap();
        assert_eq!((wr.len(), br.len()), (w.len(), b.len()), "layer {l}");
        p[wr].copy_from_slice(&w);
        p[br].copy_from_slice(&b);
    }
    p
}

/// The actor head: `[μ | ℓ]` columns from SB3's two linear heads (or gSDE's μ alone).
fn head_params(net: &Mlp, mu: &Value, log_std: Option<&Value>) -> Vec<f32> {
    let (wm, k, d) = transpose(&mu["weight"]);
    let mut bias = f32s(&mu["bias"]);
    let width = net.output_dim();
    let mut w = vec![0.0; k * width];
    for i in 0..k {
        w[i * width..i * width + d].copy_from_slice(&wm[i * d..(i + 1) * d]);
    }
    if let Some(ls) = log_std {
        let (wl, _, _) = transpose(&ls["weight"]);
        for i in 0..k {
            w[i * width + d..(i + 1) * width].copy_from_slice(&wl[i * d..(i + 1) * d]);
        }
        bias.extend(f32s(&ls["bias"]));
    }
    let mut p = vec![0.0; net.num_params()];
    let (wr, br) = net.layer_ranges(0).unwrap();
    p[wr].copy_from_slice(&w);
    p[br].copy_from_slice(&bias);
    p
}

/// Every weight of the agent as SB3's state `s` would set it.
struct Weights {
    trunk: Vec<f32>,
    head: Vec<f32>,
    log_std: Vec<f32>,
    critics: Vec<Vec<f32>>,
    targets: Vec<Vec<f32>>,
    log_ent_coef: Option<f32>,
}

fn weights(agent: &Sac, s: &Value, sde: bool) -> Weights {
    let actor = agent.actor();
    let latent = s["actor_latent"].as_array().unwrap();
    let nets =
        |key: &str, i: usize| mlp_params(&agent.critics().nets[i], s[key][i].as_array().unwrap());
    let n = agent.critics().len();
    Weights {
        trunk: mlp_params(&actor.trunk, latent),
        head: head_params(
            &actor.head,
            &s["actor_mu"],
            (!sde).then(|| &s["actor_log_std"]),
        ),
        log_std: if sde {
            f32s(&s["actor_log_std"])
        } else {
            vec![]
        },
        critics: (0..n).map(|i| nets("critic", i)).collect(),
        targets: (0..n).map(|i| nets("critic_target", i)).collect(),
        log_ent_coef: s.get("log_ent_coef").map(|v| v.as_f64().unwrap() as f32),
    }
}

fn load(agent: &mut Sac, w: &Weights) {
    let a = agent.actor_mut();
    a.trunk.params.copy_from_slice(&w.trunk);
    a.head.params.copy_from_slice(&w.head);
    a.log_std.copy_from_slice(&w.log_std);
    let c = agent.critics_mut();
    for i in 0..w.critics.len() {
        c.nets[i].params.copy_from_slice(&w.critics[i]);
        c.targets[i].params.copy_from_slice(&w.targets[i]);
    }
    if let Some(l) = w.log_ent_coef {
        agent.set_log_ent_coef(l);
    }
}

/// Largest `|a − b| / (atol + rtol·|b|)`; ≤ 1 passes.
fn worst(a: &[f32], b: &[f32], atol: f32, rtol: f32) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / (atol + rtol * y.abs()))
        .fold(0.0, f32::max)
}

#[test]
fn one_sac_update_matches_stable_baselines3() {
    let fx: Value = serde_json::from_str(FIXTURE).unwrap();
    let cases = fx["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let d = case["act_dim"].as_u64().unwrap() as usize;
        let sde = case["use_sde"].as_bool().unwrap();
        let ent_coef = match &case["ent_coef"] {
            Value::String(s) if s == "auto" => EntCoef::Auto { initial: 1.0 },
            v => EntCoef::Fixed(v.as_f64().unwrap()),
        };
        let cfg = SacConfig {
            learning_rate: Schedule::Constant(case["learning_rate"].as_f64().unwrap()),
            batch_size: 16,
            tau: case["tau"].as_f64().unwrap(),
            gamma: case["gamma"].as_f64().unwrap(),
            ent_coef,
            target_update_interval: case["target_update_interval"].as_u64().unwrap(),
            use_sde: sde,
            net_arch: case["net_arch"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as usize)
                .collect(),
            ..SacConfig::default()
        };
        let space = Space::Box {
            low: vec![-2.0; d],
            high: vec![2.0; d],
        };
        let mut agent = Sac::new(cfg, 3, &space, 0).unwrap();
        assert_eq!(
            agent.target_entropy(),
            case["target_entropy"].as_f64().unwrap() as f32
        );
        let w0 = weights(&agent, &case["initial"], sde);
        load(&mut agent, &w0);
        for (ci, call) in case["calls"].as_array().unwrap().iter().enumerate() {
            let mut stats = Vec::new();
            let batches = call["batches"].as_array().unwrap();
            let noises = call["noise"].as_array().unwrap();
            for (g, (bt, nz)) in batches.iter().zip(noises).enumerate() {
                let batch = ContinuousBatch {
                    obs: f32s(&bt["obs"]),
                    next_obs: f32s(&bt["next_obs"]),
                    actions: f32s(&bt["actions"]),
                    rewards: f32s(&bt["rewards"]),
                    dones: f32s(&bt["dones"]),
                };
                let noise = if sde {
                    StepNoise::Sde {
                        matrix: f32s(&nz["matrix"]),
                    }
                } else {
                    StepNoise::Gaussian {
                        obs: f32s(&nz["obs"]),
                        next_obs: f32s(&nz["next_obs"]),
                    }
                };
                stats.push(agent.train_step(&batch, &noise, g).unwrap());
            }
            let n = stats.len() as f64;
            let mean = |f: &dyn Fn(&gprl_rl::sac::StepStats) -> f32| {
                stats.iter().map(|s| f(s) as f64).sum::<f64>() / n
            };
            let logs = &call["logs"];
            let mut got = vec![
                ("critic_loss", mean(&|s| s.critic_loss)),
                ("actor_loss", mean(&|s| s.actor_loss)),
                ("ent_coef", mean(&|s| s.ent_coef)),
            ];
            if logs.get("ent_coef_loss").is_some() {
                got.push(("ent_coef_loss", mean(&|s| s.ent_coef_loss.unwrap())));
            }
            for (k, v) in got {
                let want = logs[k].as_f64().unwrap();
                assert!(
                    (v - want).abs() <= 2e-6 + 2e-5 * want.abs(),
                    "{name} call {ci}: {k} {v} vs SB3 {want}"
                );
            }
            let want = weights(&agent, &call["after"], sde);
            let a = agent.actor();
            let c = agent.critics();
            let mut report = vec![
                (
                    "actor trunk",
                    worst(&a.trunk.params, &want.trunk, 1e-6, 1e-4),
                ),
                ("actor head", worst(&a.head.params, &want.head, 1e-6, 1e-4)),
                (
                    "actor log_std",
                    worst(&a.log_std, &want.log_std, 1e-6, 1e-4),
                ),
            ];
            for i in 0..c.len() {
                report.push((
                    "critic",
                    worst(&c.nets[i].params, &want.critics[i], 1e-6, 1e-4),
                ));
                report.push((
                    "target",
                    worst(&c.targets[i].params, &want.targets[i], 1e-6, 1e-4),
                ));
            }
            if let Some(l) = want.log_ent_coef {
                report.push((
                    "log_ent_coef",
                    worst(&[agent.log_ent_coef()], &[l], 1e-6, 1e-4),
                ));
            }
            for (what, err) in report {
                assert!(
                    err <= 1.0,
                    "{name} call {ci}: {what} off by {err} tolerances"
                );
            }
        }
    }
}
