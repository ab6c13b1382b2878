//! API behaviour of the classic envs, the registry, wrappers, policies and rollouts:
//! determinism, typed errors, time limits, snapshots, normalisation, rendering.

use gprl_envs::classic::cartpole_swingup::swingup_reward;
use gprl_envs::wrappers::RunningMeanStd;
use gprl_envs::{
    list, make, render_episode, rollout, Action, Env, EnvError, EpisodeEnd, EpisodeStatistics,
    NormalizeConfig, NormalizeObservation, Policy, PolicyKind, RenderConfig, RolloutConfig, Space,
    Vector,
};
use rand::SeedableRng;

const CLASSIC: [&str; 7] = [
    "CartPole-v1",
    "Acrobot-v1",
    "MountainCar-v0",
    "MountainCarContinuous-v0",
    "Pendulum-v1",
    "CartPoleSwingUp-v0",
    "QubeSwingUp-v0",
];

/// One episode with the seeded random policy, as (obs bits, reward bits, flags) per step.
fn episode_bits(name: &str, seed: u64) -> Vec<(Vec<u64>, u64, bool, bool)> {
    let mut env = make(name).unwrap();
    let mut policy = Policy::new(PolicyKind::Random, name, env.action_space(), seed).unwrap();
    let mut obs = env.reset(Some(seed)).unwrap();
    let mut out = Vec::new();
    loop {
        let s = env.step(&policy.act(&obs).unwrap()).unwrap();
        out.push((
            s.obs.iter().map(|x| x.to_bits()).collect(),
            s.reward.to_bits(),
            s.terminated,
            s.truncated,
        ));
        obs = s.obs;
        if s.terminated || s.truncated {
            return out;
        }
    }
}

#[test]
fn same_seed_same_episode_bit_for_bit() {
    for name in CLASSIC {
        let a = episode_bits(name, 7);
        assert_eq!(a, episode_bits(name, 7), "{name}");
        assert_ne!(
            a,
            episode_bits(name, 8),
            "{name}: a different seed should differ"
        );
    }
}

#[test]
fn registry_lists_names_spaces_and_limits() {
    let all = list();
    let want = [
        ("CartPole-v1", 500),
        ("Acrobot-v1", 500),
        ("MountainCar-v0", 200),
        ("MountainCarContinuous-v0", 999),
        ("Pendulum-v1", 200),
        ("LunarLander-v3", 1000),
        ("LunarLanderContinuous-v3", 1000),
        ("CartPoleSwingUp-v0", 500),
        ("QubeSwingUp-v0", 250),
    ];
    for (name, limit) in want {
        let info = all
            .iter()
            .find(|i| i.name == name)
            .unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(info.max_episode_steps, limit);
        let env = make(name).unwrap();
        assert_eq!(env.id(), name);
        assert_eq!(env.max_episode_steps(), Some(limit));
        assert_eq!(info.action_space, env.action_space());
    }
    let json = serde_json::to_string(&all).unwrap();
    assert!(json.contains("\"type\":\"discrete\"") && json.contains("\"max_episode_steps\":999"));
    assert!(
        json.contains("\"high\":[4.800000190734863,\"inf\","),
        "infinite bounds as strings: {json}"
    );
    assert_eq!(
        all.iter()
            .find(|i| i.name == "LunarLanderContinuous-v3")
            .unwrap()
            .action_space,
        Space::Box {
            low: vec![-1.0, -1.0],
            high: vec![1.0, 1.0]
        }
    );
}

#[test]
fn typed_errors() {
    assert!(matches!(
        make("CartPole-v9"),
        Err(EnvError::UnknownEnv { .. })
    ));
    let mut env = make("CartPole-v1").unwrap();
    assert!(matches!(
        env.step(&Action::Discrete(0)),
        Err(EnvError::NeedsReset { .. })
    ));
    env.reset(Some(0)).unwrap();
    assert!(matches!(
        env.set_state(&[0.0; 3]),
        Err(EnvError::ShapeMismatch {
            expected: 4,
            got: 3,
            ..
        })
    ));
    assert!(matches!(
        env.set_state(&[0.0, f64::NAN, 0.0, 0.0]),
        Err(EnvError::NonFinite { .. })
    ));
    assert!(matches!(
        env.step(&Action::Discrete(2)),
        Err(EnvError::InvalidAction { .. })
    ));
    assert!(matches!(
        env.step(&Action::Continuous(Vector::from([1.0]))),
        Err(EnvError::InvalidAction { .. })
    ));
    // terminate: pole past 12 degrees
    env.set_state(&[0.0, 0.0, 0.3, 0.0]).unwrap();
    let s = env.step(&Action::Discrete(0)).unwrap();
    assert!(s.terminated && !s.truncated);
    assert!(matches!(
        env.step(&Action::Discrete(0)),
        Err(EnvError::NeedsReset { .. })
    ));

    let mut p = make("Pendulum-v1").unwrap();
    p.reset(Some(0)).unwrap();
    for bad in [vec![2.5], vec![f64::NAN], vec![0.0, 0.0]] {
        let a = Action::Continuous(Vector::from_slice(&bad).unwrap());
        assert!(
            matches!(p.step(&a), Err(EnvError::InvalidAction { .. })),
            "{bad:?}"
        );
    }
    assert!(matches!(
        p.set_state(&[0.0; 4]),
        Err(EnvError::ShapeMismatch { expected: 2, .. })
    ));
    let space = p.action_space();
    assert!(space.action_from_values(&[3.0]).is_err());
    assert!(space.actions_from_values(&[0.5, -0.5, 1.0]).unwrap().len() == 3);
    assert!(Space::Discrete { n: 3 }
        .actions_from_values(&[0.0, 1.5])
        .is_err());
    assert!(
        gprl_envs::classic::Pendulum::new(gprl_envs::classic::PendulumConfig { g: f64::INFINITY })
            .is_err()
    );
}

#[test]
fn time_limit_truncates_and_is_not_termination() {
    let mut env = make("Pendulum-v1").unwrap();
    env.reset(Some(3)).unwrap();
    let a = Action::Continuous(Vector::from([0.0]));
    for t in 1..=200 {
        let s = env.step(&a).unwrap();
        assert!(!s.terminated);
        assert_eq!(s.truncated, t == 200, "step {t}");
    }
    assert!(matches!(env.step(&a), Err(EnvError::NeedsReset { .. })));
    env.reset(None).unwrap();
    assert!(!env.step(&a).unwrap().truncated);
}

#[test]
fn snapshots_are_independent_copies() {
    for name in CLASSIC {
        let mut env = make(name).unwrap();
        let mut policy = Policy::new(PolicyKind::Random, name, env.action_space(), 1).unwrap();
        let mut obs = env.reset(Some(1)).unwrap();
        for _ in 0..5 {
            obs = env.step(&policy.act(&obs).unwrap()).unwrap().obs;
        }
        let mut copy = env.clone();
        let a = policy.act(&obs).unwrap();
        let s1 = copy.step(&a).unwrap();
        let s1b = copy.step(&a);
        let s2 = env.step(&a).unwrap();
        assert_eq!(s1, s2, "{name}");
        assert_eq!(copy.state().len(), env.state().len());
        if let Ok(sb) = s1b {
            assert_ne!(
                sb.obs, s2.obs,
                "{name}: the copy moved on, the original did not"
            );
        }
    }
}

#[test]
fn set_state_round_trips() {
    for name in CLASSIC {
        let mut env = make(name).unwrap();
        env.reset(Some(2)).unwrap();
        let s = env.state();
        let mut other = make(name).unwrap();
        other.reset(Some(99)).unwrap();
        other.set_state(&s).unwrap();
        assert_eq!(other.observe(), env.observe(), "{name}");
    }
}

#[test]
fn running_normalisation_matches_closed_form() {
    let inner = make("CartPole-v1").unwrap();
    let mut env = NormalizeObservation::new(
        inner,
        NormalizeConfig {
            skip: vec![1],
            ..Default::default()
        },
    )
    .unwrap();
    let mut raw = vec![env.reset(Some(5)).unwrap_or_else(|e| panic!("{e}"))];
    raw[0] = env.raw_observe();
    let mut last = None;
    for t in 0..30 {
        match env.step(&Action::Discrete(t % 2)) {
            Ok(s) => {
                raw.push(env.raw_observe());
                last = Some(s.obs);
                if s.terminated || s.truncated {
                    break;
                }
            }
            Err(e) => panic!("{e}"),
        }
    }
    // prior (mean 0, var 1, count 1e-4) combined with the data, as SB3's RunningMeanStd
    let n = raw.len() as f64;
    let c0 = 1e-4;
    let stats: &RunningMeanStd = env.stats();
    for d in 0..4 {
        let m_d = raw.iter().map(|o| o[d]).sum::<f64>() / n;
        let m2_d = raw.iter().map(|o| (o[d] - m_d).powi(2)).sum::<f64>();
        let mean = n * m_d / (n + c0);
        let var = (c0 + m2_d + m_d * m_d * c0 * n / (n + c0)) / (n + c0);
        assert!((stats.mean[d] - mean).abs() < 1e-12, "mean {d}");
        assert!((stats.var[d] - var).abs() < 1e-12 * var.max(1.0), "var {d}");
    }
    let last = last.unwrap();
    let raw_last = raw.last().unwrap();
    assert_eq!(last[1], raw_last[1], "skipped dimension stays raw");
    let want0 = ((raw_last[0] - stats.mean[0]) / (stats.var[0] + 1e-8).sqrt()).clamp(-10.0, 10.0);
    assert!((last[0] - want0).abs() < 1e-12);
    // frozen statistics do not move
    env.set_training(false);
    let before = env.stats().clone();
    env.reset(None).unwrap();
    env.step(&Action::Discrete(0)).unwrap();
    assert_eq!(env.stats(), &before);
    assert!(NormalizeObservation::new(
        make("CartPole-v1").unwrap(),
        NormalizeConfig {
            skip: vec![4],
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn episode_statistics_sum_rewards() {
    let mut env = EpisodeStatistics::new(make("MountainCar-v0").unwrap());
    let mut obs = env.reset(Some(0)).unwrap();
    let (mut ret, mut len) = (0.0, 0);
    loop {
        let s = env
            .step(&gprl_envs::heuristic("MountainCar-v0", &obs).unwrap())
            .unwrap();
        ret += s.reward;
        len += 1;
        obs = s.obs;
        if s.terminated || s.truncated {
            break;
        }
    }
    let last = env.last_episode().unwrap();
    assert_eq!((last.episode_return, last.length), (ret, len));
    assert_eq!(env.episodes(), 1);
}

#[test]
fn sampled_actions_lie_in_their_spaces() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let spaces = [
        Space::Discrete { n: 3 },
        Space::Box {
            low: vec![-2.0, 0.0],
            high: vec![2.0, 0.5],
        },
        Space::Box {
            low: vec![f64::NEG_INFINITY, 1.0],
            high: vec![f64::INFINITY, f64::INFINITY],
        },
    ];
    for s in &spaces {
        let mut seen = std::collections::HashSet::new();
        for _ in 0..500 {
            let a = s.sample(&mut rng);
            assert!(s.contains(&a), "{a:?} not in {s:?}");
            if let Action::Discrete(i) = a {
                seen.insert(i);
            }
        }
        if let Space::Discrete { n } = s {
            assert_eq!(seen.len(), *n);
        }
    }
}

/// Returns of the heuristic controllers over 5 seeded episodes.
#[test]
fn heuristics_solve_their_tasks() {
    let mean = |name: &str| {
        let cfg = RolloutConfig {
            env: name.into(),
            policy: PolicyKind::Heuristic,
            episodes: 5,
            seed: 0,
            ..Default::default()
        };
        rollout(&cfg).unwrap().1
    };
    assert_eq!(mean("CartPole-v1").mean_return, 500.0);
    assert!(mean("Acrobot-v1").mean_return > -200.0);
    assert!(mean("MountainCar-v0").mean_return > -200.0);
    assert!(mean("MountainCarContinuous-v0").mean_return > 80.0);
    assert!(
        mean("Pendulum-v1").mean_return > -400.0,
        "{}",
        mean("Pendulum-v1").mean_return
    );
    let swing = mean("CartPoleSwingUp-v0").mean_return;
    assert!(swing > 350.0, "swing-up heuristic: {swing}");
}

#[test]
fn rollout_with_fixed_actions_and_state() {
    let cfg = RolloutConfig {
        env: "CartPole-v1".into(),
        state: Some(vec![0.0, 0.0, 0.1, 0.0]),
        actions: Some(vec![1.0, 1.0, 0.0]),
        episodes: 2,
        ..Default::default()
    };
    let (steps, summary) = rollout(&cfg).unwrap();
    assert_eq!(steps.len(), 6);
    assert_eq!(summary.per_episode[0].end, EpisodeEnd::ActionsExhausted);
    assert_eq!(steps[0].obs, vec![0.0, 0.0, 0.1f32 as f64, 0.0]);
    assert_eq!(steps[0].next_obs, steps[3].next_obs);
    assert_eq!(summary.mean_length, 3.0);
    let line = serde_json::to_string(&steps[0]).unwrap();
    assert!(
        line.contains("\"action\":1") && line.contains("\"terminated\":false"),
        "{line}"
    );
    let bad = |c: RolloutConfig| assert!(rollout(&c).is_err());
    bad(RolloutConfig {
        env: "Nope-v0".into(),
        ..Default::default()
    });
    bad(RolloutConfig {
        state: Some(vec![0.0; 5]),
        ..Default::default()
    });
    bad(RolloutConfig {
        actions: Some(vec![2.0]),
        ..Default::default()
    });
    bad(RolloutConfig {
        episodes: 0,
        ..Default::default()
    });
}

#[test]
fn every_env_renders_a_frame() {
    for name in CLASSIC {
        let mut env = make(name).unwrap();
        env.reset(Some(0)).unwrap();
        let f = env.render();
        assert_eq!(f.rgb.len(), (f.width * f.height * 3) as usize);
        assert!(f.width >= 500 && f.height >= 400, "{name}");
        let inked = f
            .rgb
            .chunks(3)
            .filter(|p| p[0] < 200 || p[1] < 200 || p[2] < 200)
            .count();
        assert!(inked > 500, "{name}: something drawn ({inked} pixels)");
    }
}

#[test]
fn render_episode_writes_a_gif() {
    let dir = std::env::temp_dir().join(format!("gprl-envs-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("mc.gif");
    let cfg = RenderConfig {
        env: "MountainCar-v0".into(),
        policy: PolicyKind::Heuristic,
        seed: 1,
        out: out.clone(),
        frame_skip: 10,
        ..Default::default()
    };
    let rep = render_episode(&cfg).unwrap();
    assert_eq!(rep.end, EpisodeEnd::Terminated);
    assert_eq!(
        rep.frames,
        1 + rep.length / 10 + usize::from(rep.length % 10 != 0)
    );
    assert_eq!(&std::fs::read(&out).unwrap()[..6], b"GIF89a");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn swingup_reward_and_start() {
    let mut env = make("CartPoleSwingUp-v0").unwrap();
    let obs = env.reset(Some(0)).unwrap();
    assert!(obs[2] < -0.99, "starts hanging down");
    assert!((swingup_reward([0.0, 0.0, 0.0, 0.0], 0.0) - 1.0).abs() < 1e-15);
    assert!(swingup_reward([0.0, 0.0, std::f64::consts::PI, 0.0], 0.0).abs() < 1e-15);
    // dm_control: value 0.1 of the tolerance at the margin -> centered = (1 + 0.1) / 2
    assert!((swingup_reward([2.0, 0.0, 0.0, 0.0], 0.0) - 0.55).abs() < 1e-12);
    // quadratic control term: (4 + (1 - 0.25)) / 5 at |a| = 0.5
    assert!((swingup_reward([0.0, 0.0, 0.0, 0.0], 0.5) - 0.95).abs() < 1e-12);
    let mut ret = 0.0;
    let mut policy = Policy::new(
        PolicyKind::Random,
        "CartPoleSwingUp-v0",
        env.action_space(),
        0,
    )
    .unwrap();
    let mut o = obs;
    loop {
        let s = env.step(&policy.act(&o).unwrap()).unwrap();
        assert!((0.0..=1.0).contains(&s.reward));
        ret += s.reward;
        o = s.obs;
        if s.truncated {
            break;
        }
    }
    assert!(ret < 100.0, "a random policy does not swing up: {ret}");
}
