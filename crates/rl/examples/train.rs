//! Train a preset and print its summary as JSON (a stand-in for `gprl train` while measuring).
//!
//! `cargo run --release -p gprl-rl --example train -- PRESET [SEED] [EPISODES] [MAX_STEPS] [OUT]`
use gprl_rl::presets::preset_config;
use gprl_rl::results::train_and_eval;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("cartpole-dqn-mlp");
    let mut cfg = if name.ends_with(".toml") {
        gprl_rl::config::RunConfig::from_toml(&std::fs::read_to_string(name)?)?
    } else {
        preset_config(name)?
    };
    if let Some(s) = args.get(2) {
        cfg.seed = s.parse()?;
    }
    if let Some(e) = args.get(3) {
        cfg.episodes = e.parse()?;
    }
    if let Some(m) = args.get(4) {
        let m: u64 = m.parse()?;
        cfg.max_steps = if m == 0 { None } else { Some(m) };
    }
    let out = args.get(5).map(std::path::PathBuf::from);
    cfg.validate()?;
    let mut progress = gprl_rl::runner::FnCallback(|ctx: &gprl_rl::runner::Ctx<'_>| {
        if let Some(e) = ctx.finished {
            eprintln!(
                "episode {} return {} steps {} wall {:.1}s",
                e.episode, e.episode_return, e.total_steps, e.wall_s
            );
        }
        std::ops::ControlFlow::Continue(())
    });
    let (summary, outcome) = train_and_eval(&cfg, out.as_deref(), &mut [&mut progress])?;
    let last: Vec<f64> = outcome
        .episodes
        .iter()
        .rev()
        .take(10)
        .map(|e| e.episode_return)
        .collect();
    eprintln!(
        "last 10 train returns: {last:?}; updates: {}",
        outcome.updates.len()
    );
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
