//! Resumable imitation runs (issue 12: "every run is resumable from its run folder"): a CSIL and
//! an IQ-Learn run stopped between two episodes — before and after the first online update —
//! and continued from its saved resume point (through JSON, in a fresh agent and env) give the
//! same episodes, updates and final agent, bit for bit, as the run that never stopped.

use gprl_imitation::continuous::{ImitationAgent, ImitationConfig, Method};
use gprl_imitation::demos::{record, MpcExpert};
use gprl_rl::agent::Agent;
use gprl_rl::config::TrainConfig;
use gprl_rl::runner::{train_resumable, Resume, ResumePoint, TrainOutcome};

fn run(t: &TrainConfig, c: &ImitationConfig, resume: Resume<'_>) -> TrainOutcome {
    train_resumable(
        t,
        |env| -> gprl_rl::Result<Box<dyn Agent>> {
            let a = ImitationAgent::new(
                c.clone(),
                env.observation_space().dim(),
                &env.action_space(),
                t.seed,
            )
            .map_err(|e| gprl_rl::RlError::Checkpoint(e.to_string()))?;
            Ok(Box::new(a))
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
        .map(|e| (e.episode, e.episode_return.to_bits(), e.length))
        .collect();
    let ups: Vec<_> = o
        .updates
        .iter()
        .map(|u| (u.step, format!("{:?}", u.metrics.values)))
        .collect();
    format!("{eps:?}\n{ups:?}\n{}", o.agent.save().unwrap())
}

#[test]
fn a_resumed_imitation_run_equals_the_uninterrupted_one_bit_for_bit() {
    let demos = record(
        "Pendulum-v1",
        &mut MpcExpert::pendulum(),
        2,
        0,
        &mut |_, _| {},
    )
    .unwrap();
    let path = std::env::temp_dir().join(format!("gprl-resume-demos-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&path);
    demos.write(&path).unwrap();
    let t = TrainConfig::new("Pendulum-v1", 3, 4);
    for method in [Method::Csil, Method::Iqlearn] {
        let mut c = ImitationConfig::new(method, path.to_str().unwrap());
        c.bc.steps = 200;
        c.critic_pretrain_steps = 50;
        c.learning_starts = 300;
        c.batch_size = 16;
        c.buffer_size = 2000;
        let whole = run(&t, &c, Resume::none());
        assert_eq!(whole.episodes.len(), 4);
        assert!(!whole.updates.is_empty());
        let mut points: Vec<String> = Vec::new();
        let mut sink = |p: &ResumePoint| -> gprl_rl::Result<()> {
            points.push(serde_json::to_string(p).unwrap());
            Ok(())
        };
        let saving = run(
            &t,
            &c,
            Resume {
                from: None,
                sink: Some(&mut sink),
                every_s: 0.0,
            },
        );
        assert_eq!(
            bits(&saving),
            bits(&whole),
            "{method:?}: saving changed the run"
        );
        assert_eq!(points.len(), 3);
        // after episode 1 (200 steps: pretrained, no online update yet) and after episode 2
        // (400 steps: updates under way)
        for k in [0usize, 1] {
            let p: ResumePoint = serde_json::from_str(&points[k]).unwrap();
            let resumed = run(
                &t,
                &c,
                Resume {
                    from: Some(p),
                    sink: None,
                    every_s: 0.0,
                },
            );
            assert_eq!(
                bits(&resumed),
                bits(&whole),
                "{method:?} resumed after episode {k}"
            );
        }
    }
    let _ = std::fs::remove_file(&path);
}
