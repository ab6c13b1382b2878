//! Solve checks: without `keep_best` they end at the first solve; `keep_checking` keeps them
//! going for the whole run (a learning curve of checks), and
//! a run file without it serialises exactly as before.

use gprl_rl::agent::Agent;
use gprl_rl::config::{SolveCheck, TrainConfig};
use gprl_rl::random::RandomAgent;
use gprl_rl::runner::{train, TrainOutcome};

fn run(keep_checking: bool) -> (TrainConfig, TrainOutcome) {
    let mut t = TrainConfig::new("CartPole-v1", 4, 12);
    t.solve_check = Some(SolveCheck {
        every_episodes: 2,
        episodes: 2,
        // a random policy passes at once
        threshold: 1.0,
        stop_when_solved: false,
        keep_best: false,
        keep_checking,
    });
    let out = train::<_, gprl_rl::RlError>(
        &t,
        |env| -> gprl_rl::Result<Box<dyn Agent>> {
            Ok(Box::new(RandomAgent::new(&env.action_space(), 4)?))
        },
        &mut [],
    )
    .unwrap();
    (t, out)
}

#[test]
fn checks_stop_at_the_first_solve_unless_kept_going() {
    let (t0, plain) = run(false);
    let (t1, kept) = run(true);
    assert_eq!(plain.checks.len(), 1, "the checks end at the first solve");
    assert_eq!(kept.checks.len(), 6, "every second of 12 episodes");
    assert_eq!(plain.checks[0].episode, kept.checks[0].episode);
    assert_eq!(
        plain.checks[0].mean_return.to_bits(),
        kept.checks[0].mean_return.to_bits()
    );
    // the training episodes are the same up to the second check (a check acts with the agent,
    // and a random agent's actions come from its own stream)
    let rets = |o: &TrainOutcome| -> Vec<u64> {
        o.episodes[..4]
            .iter()
            .map(|e| e.episode_return.to_bits())
            .collect()
    };
    assert_eq!(rets(&plain), rets(&kept));
    // only a set flag is written
    let s0 = serde_json::to_string(&t0.solve_check).unwrap();
    let s1 = serde_json::to_string(&t1.solve_check).unwrap();
    assert!(!s0.contains("keep_checking"), "{s0}");
    assert!(s1.contains("\"keep_checking\":true"), "{s1}");
}
