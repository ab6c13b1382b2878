//! Diagnostics: train GP-Q on a TOML config, print one line per episode (return, env steps, wall
//! seconds, last negative ELBO per datum) as it goes, then the solve-check result, the Q
//! posterior at a few normalised states and the model's parameters.
//! `--example gpq_diag -- CONFIG.toml [EPISODES] [SEED]` (EPISODES 0 = the config's).
use gprl_envs::Obs;
use gprl_rl::config::RunConfig;
use gprl_rl::runner::{train, Callback, Ctx, FnCallback};
use std::io::Write;
use std::ops::ControlFlow;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: gpq_diag CONFIG.toml [EPISODES] [SEED]")?;
    let mut cfg = RunConfig::from_toml(&std::fs::read_to_string(path)?)?;
    let episodes: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0);
    if episodes > 0 {
        cfg.episodes = episodes;
    }
    if let Some(s) = args.get(3) {
        cfg.seed = s.parse()?;
    }
    let mut neg_elbo = f64::NAN;
    let mut cb = FnCallback(|ctx: &Ctx<'_>| {
        if let Some(v) = ctx.metrics.values.get("neg_elbo") {
            neg_elbo = *v;
        }
        if let Some(ep) = ctx.finished {
            println!(
                "ep {} return {:.1} steps {} wall {:.1} neg_elbo {:.4}",
                ctx.episode, ep.episode_return, ctx.step, ctx.wall_s, neg_elbo
            );
            let _ = std::io::stdout().flush();
        }
        ControlFlow::Continue(())
    });
    let callbacks: &mut [&mut dyn Callback] = &mut [&mut cb];
    let out = train(&cfg, callbacks)?;
    println!(
        "trained {} episodes, {} steps, {:.1} s; solved after {:?} s / {:?} steps",
        out.episodes.len(),
        out.steps,
        out.wall_s,
        out.time_to_solve_s,
        out.steps_to_solve
    );
    let d = if cfg.env.starts_with("LunarLander") {
        8
    } else {
        4
    };
    for k in 0..4 {
        let s: Vec<f64> = (0..d).map(|i| if i % 4 == k { 1.0 } else { 0.0 }).collect();
        println!("q{s:?} = {:?}", out.agent.q_values(&Obs::from_slice(&s)?)?);
    }
    let st = out.agent.save()?;
    let txt = st.to_string();
    let j = txt.find("\"noise\"").unwrap_or(0);
    println!("noise: {}", &txt[j..(j + 60).min(txt.len())]);
    Ok(())
}
