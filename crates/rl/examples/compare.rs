//! Run `gprl_rl::compare::compare` (a stand-in for `gprl compare` while measuring).
//!
//! `--example compare -- SUITE SEEDS [PRESETS,comma,separated|all] [EPISODES|0] [OUT.json] [THREADS]`
use gprl_rl::compare::{compare, CompareOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let suite = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("cartpole")
        .parse()?;
    let seeds: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2);
    let mut opts = CompareOptions::new(suite, seeds);
    if let Some(p) = args.get(3).filter(|p| *p != "all") {
        opts.presets = Some(p.split(',').map(String::from).collect());
    }
    if let Some(e) = args.get(4).map(|s| s.parse::<u64>()).transpose()? {
        opts.episodes = if e == 0 { None } else { Some(e) };
    }
    opts.threads = args.get(6).map(|s| s.parse()).transpose()?;
    let report = compare(&opts, &|r| {
        let m = r.eval_returns.iter().sum::<f64>() / r.eval_returns.len().max(1) as f64;
        eprintln!(
            "done {} seed {}: eval mean {m:.1}, train {:.1}s, {} steps",
            r.preset, r.seed, r.train_wall_s, r.train_steps
        );
    })?;
    println!("{}", report.to_markdown());
    if let Some(out) = args.get(5) {
        std::fs::write(out, serde_json::to_string(&report)?)?;
    }
    Ok(())
}
