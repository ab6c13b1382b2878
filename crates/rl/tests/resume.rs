//! Resumable training: a SAC run stopped between two episodes and continued from its saved
//! [`ResumePoint`] (through JSON, in a fresh agent and env) gives the same episodes, updates,
//! solve checks and final agent, bit for bit, as the run that never stopped.

use gprl_envs::NormalizeConfig;
use gprl_rl::agent::Agent;
use gprl_rl::config::{SolveCheck, TrainConfig};
use gprl_rl::runner::{train_resumable, Resume, ResumePoint, TrainOutcome};
use gprl_rl::sac::{Sac, SacConfig};

fn cfg() -> (TrainConfig, SacConfig) {
    let mut t = TrainConfig::new("Pendulum-v1", 3, 5);
    t.normalize = Some(NormalizeConfig::default());
    t.solve_check = Some(SolveCheck {
        every_episodes: 2,
        episodes: 1,
        threshold: 1e9,
        stop_when_solved: false,
        keep_best: true,
        keep_checking: false,
    });
    let sac = SacConfig {
        net_arch: vec![16, 16],
        batch_size: 32,
        learning_starts: 150,
        total_timesteps: 1000,
        ..SacConfig::default()
    };
    (t, sac)
}

fn run(t: &TrainConfig, sac: &SacConfig, resume: Resume<'_>) -> TrainOutcome {
    train_resumable(
        t,
        |env| -> gprl_rl::Result<Box<dyn Agent>> {
            let obs_dim = env.observation_space().dim();
            Ok(Box::new(Sac::new(
                sac.clone(),
                obs_dim,
                &env.action_space(),
                t.seed,
            )?))
        },
        &mut [],
        resume,
    )
    .unwrap()
}

fn bits(o: &TrainOutcome) -> String {
    let eps: Vec<_> = o
        .episodes
        .iter()
        .map(|e| {
            (
                e.episode,
                e.episode_return.to_bits(),
                e.length,
                e.total_steps,
            )
        })
        .collect();
    let ups: Vec<_> = o
        .updates
        .iter()
        .map(|u| (u.step, format!("{:?}", u.metrics.values)))
        .collect();
    let checks: Vec<_> = o.checks.iter().map(|c| c.mean_return.to_bits()).collect();
    format!(
        "{eps:?}\n{ups:?}\n{checks:?}\n{}\n{:?}",
        o.agent.save().unwrap(),
        o.obs_stats
    )
}

#[test]
fn a_resumed_run_equals_the_uninterrupted_one_bit_for_bit() {
    let (t, sac) = cfg();
    let whole = run(&t, &sac, Resume::none());
    assert_eq!(whole.episodes.len(), 5);
    // Save after every episode; keep the point after episode 1 (before the first update at
    // step 150 < 400, so the buffer, counters and checks all cross the seam) and the one after 3.
    let mut points: Vec<String> = Vec::new();
    let mut sink = |p: &ResumePoint| -> gprl_rl::Result<()> {
        points.push(serde_json::to_string(p).unwrap());
        Ok(())
    };
    let saving = run(
        &t,
        &sac,
        Resume {
            from: None,
            sink: Some(&mut sink),
            every_s: 0.0,
        },
    );
    assert_eq!(bits(&saving), bits(&whole), "saving changed the run");
    assert_eq!(points.len(), 4);
    for k in [0usize, 1, 3] {
        let p: ResumePoint = serde_json::from_str(&points[k]).unwrap();
        assert_eq!(p.next_episode, k as u64 + 1);
        let resumed = run(
            &t,
            &sac,
            Resume {
                from: Some(p),
                sink: None,
                every_s: 0.0,
            },
        );
        assert_eq!(bits(&resumed), bits(&whole), "resumed after episode {k}");
    }
}

#[test]
fn a_point_of_another_agent_shape_is_refused() {
    let (t, sac) = cfg();
    let mut points: Vec<ResumePoint> = Vec::new();
    let mut sink = |p: &ResumePoint| -> gprl_rl::Result<()> {
        points.push(p.clone());
        Ok(())
    };
    run(
        &t,
        &sac,
        Resume {
            from: None,
            sink: Some(&mut sink),
            every_s: 0.0,
        },
    );
    let other = SacConfig {
        net_arch: vec![8],
        ..sac
    };
    let err = train_resumable(
        &t,
        |env| -> gprl_rl::Result<Box<dyn Agent>> {
            Ok(Box::new(Sac::new(
                other.clone(),
                env.observation_space().dim(),
                &env.action_space(),
                t.seed,
            )?))
        },
        &mut [],
        Resume {
            from: Some(points.remove(0)),
            sink: None,
            every_s: 0.0,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("does not match"), "{err}");
}
