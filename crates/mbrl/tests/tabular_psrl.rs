//! Tabular PSRL (Osband, Russo & Van Roy 2013): sublinear regret on RiverSwim and a random MDP,
//! and PSRL beats ε-greedy certainty equivalence on RiverSwim.

use gprl_mbrl::lq::log_log_slope;
use gprl_mbrl::tabular::{run_tabular, RewardPrior, TabularAgent, TabularConfig, TabularMdp};
use gprl_mbrl::MbrlError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Mean cumulative regret over `seeds` and its log-log slope over the last 90 % of episodes.
fn mean_curve(mdp: &TabularMdp, agent: TabularAgent, episodes: usize, seeds: u64) -> Vec<f64> {
    mean_curve_with(mdp, agent, RewardPrior::KnownVariance, episodes, seeds)
}

fn mean_curve_with(
    mdp: &TabularMdp,
    agent: TabularAgent,
    prior: RewardPrior,
    episodes: usize,
    seeds: u64,
) -> Vec<f64> {
    let mut mean = vec![0.0; episodes];
    for seed in 0..seeds {
        let mut cfg = TabularConfig::new(agent, episodes, seed);
        cfg.reward_var = 0.01;
        cfg.reward_prior = prior;
        let run = run_tabular(mdp, &cfg).unwrap();
        assert_eq!(run.cumulative_regret.len(), episodes);
        for (m, r) in mean.iter_mut().zip(&run.cumulative_regret) {
            *m += r / seeds as f64;
        }
    }
    mean
}

fn slope(curve: &[f64]) -> f64 {
    let n = curve.len();
    let t: Vec<f64> = (n / 10..n).map(|i| (i + 1) as f64).collect();
    log_log_slope(&t, &curve[n / 10..])
}

#[test]
fn psrl_regret_is_sublinear_on_river_swim_and_beats_epsilon_greedy() {
    let mdp = TabularMdp::river_swim(6, 20, 0.1);
    let psrl = mean_curve(&mdp, TabularAgent::Psrl, 400, 5);
    let s = slope(&psrl);
    eprintln!(
        "RiverSwim PSRL: slope {s:.3}, regret after 400 episodes {:.3}",
        psrl[399]
    );
    assert!(s < 0.75, "log-log slope {s}, final regret {}", psrl[399]);
    let eps = mean_curve(&mdp, TabularAgent::EpsilonGreedy { epsilon: 0.1 }, 400, 5);
    eprintln!(
        "RiverSwim ε-greedy: slope {:.3}, regret {:.3}",
        slope(&eps),
        eps[399]
    );
    assert!(
        psrl[399] < eps[399],
        "PSRL {} vs ε-greedy {}",
        psrl[399],
        eps[399]
    );
}

#[test]
fn psrl_regret_is_sublinear_on_a_random_mdp() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mdp = TabularMdp::random(8, 3, 10, 0.1, &mut rng);
    let psrl = mean_curve(&mdp, TabularAgent::Psrl, 600, 5);
    let s = slope(&psrl);
    eprintln!(
        "random MDP PSRL: slope {s:.3}, regret after 600 episodes {:.3}",
        psrl[599]
    );
    assert!(s < 0.75, "log-log slope {s}, final regret {}", psrl[599]);
}

#[test]
fn psrl_with_a_normal_gamma_reward_prior_is_sublinear_too() {
    let mdp = TabularMdp::river_swim(6, 20, 0.1);
    let prior = RewardPrior::NormalGamma {
        shape: 1.0,
        rate: 0.01,
    };
    let psrl = mean_curve_with(&mdp, TabularAgent::Psrl, prior, 400, 5);
    let s = slope(&psrl);
    eprintln!(
        "RiverSwim PSRL, Normal-Gamma: slope {s:.3}, regret {:.3}",
        psrl[399]
    );
    assert!(s < 0.75, "log-log slope {s}, final regret {}", psrl[399]);
}

#[test]
fn bad_tabular_config_is_a_typed_error() {
    let mdp = TabularMdp::river_swim(4, 10, 0.0);
    let mut cfg = TabularConfig::new(TabularAgent::Psrl, 0, 0);
    assert!(matches!(
        run_tabular(&mdp, &cfg),
        Err(MbrlError::InvalidConfig {
            field: "episodes",
            ..
        })
    ));
    cfg.episodes = 1;
    cfg.agent = TabularAgent::EpsilonGreedy { epsilon: 2.0 };
    assert!(run_tabular(&mdp, &cfg).is_err());
    cfg.agent = TabularAgent::Psrl;
    cfg.reward_prior = RewardPrior::NormalGamma {
        shape: 0.0,
        rate: 1.0,
    };
    assert!(matches!(
        run_tabular(&mdp, &cfg),
        Err(MbrlError::InvalidConfig {
            field: "reward_prior.shape",
            ..
        })
    ));
    cfg.reward_prior = RewardPrior::KnownVariance;
    let mut bad = mdp.clone();
    bad.p[0] = 0.5;
    cfg.agent = TabularAgent::Psrl;
    assert!(run_tabular(&bad, &cfg).is_err());
}
