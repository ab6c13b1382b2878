//! `gprl compare --suite csil` end to end at a tiny budget (issue 12 item 3): the demonstrations
//! and the normalisation recorded once, a run folder per run, the report, and a second call
//! that reuses the finished runs instead of rerunning them.

use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

use gprl_experiments::imitation::suite::{run_suite, SuiteOptions};

#[test]
fn a_tiny_suite_runs_reports_and_resumes() {
    let dir = std::env::temp_dir().join(format!("gprl_csil_suite_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = SuiteOptions {
        tasks: vec!["pendulum".into()],
        methods: vec!["sac".into()],
        seeds: Some(1),
        steps: Some(400),
        threads: 1,
        ..Default::default()
    };
    let lines = Mutex::new(Vec::new());
    let log = |l: &str| lines.lock().unwrap().push(l.to_string());
    let r = run_suite(&dir, &o, &log, &AtomicBool::new(false)).unwrap();
    assert_eq!(r.baselines.len(), 1);
    let b = &r.baselines[0];
    // 50 uniform-random episodes of Pendulum average about -1200; the committed SAC actor
    // swings up from every start
    assert!((-1400.0..-1000.0).contains(&b.random), "{}", b.random);
    assert!(b.demonstrator > -250.0, "{}", b.demonstrator);
    assert!(b.expert.contains("pendulum-sac-actor"), "{}", b.expert);
    assert_eq!(r.cells.len(), 1);
    assert_eq!(r.runs.len(), 1);
    let run = &r.runs[0];
    assert_eq!(
        run.dir,
        dir.join("runs/pendulum-sac-s0").display().to_string()
    );
    // 400 steps = 2 episodes: a check every 5 episodes never ran; the score is the final eval
    assert!(run.checks.is_empty());
    assert!((run.normalised - b.normalise(run.score)).abs() < 1e-12);
    assert!(lines
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.contains("done: pendulum-sac-s0")));
    // A second call reads the finished run back: nothing reruns, the same report.
    lines.lock().unwrap().clear();
    let again = run_suite(&dir, &o, &log, &AtomicBool::new(false)).unwrap();
    assert_eq!(again, r);
    assert!(!lines.lock().unwrap().iter().any(|l| l.contains("done:")));
    // The suite's SAC learns for the suite's budget, not the preset's.
    let cfg = gprl_experiments::results::read_config(&dir.join("runs/pendulum-sac-s0")).unwrap();
    match cfg.agent {
        gprl_experiments::config::AgentConfig::Sac(s) => assert_eq!(s.total_timesteps, 400),
        other => panic!("{other:?}"),
    }
    // Other settings never reuse a finished run of the old ones.
    let o2 = SuiteOptions {
        steps: Some(500),
        ..o.clone()
    };
    let e = run_suite(&dir, &o2, &log, &AtomicBool::new(false)).unwrap_err();
    assert!(e.to_string().contains("another config"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
