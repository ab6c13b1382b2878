//! Diagnostics: train GP-Q on a TOML config for N episodes, print the Q posterior at a few
//! normalised states and the model's kernel / likelihood parameters.
use gprl_envs::Obs;
use gprl_rl::config::RunConfig;
use gprl_rl::runner::train;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut cfg = RunConfig::from_toml(&std::fs::read_to_string(&args[1])?)?;
    cfg.episodes = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(30);
    let out = train(&cfg, &mut [])?;
    let rets: Vec<f64> = out.episodes.iter().map(|e| e.episode_return).collect();
    println!("returns {rets:?}");
    for s in [
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, -1.0, -1.0],
        [1.0, 1.0, 0.0, 0.0],
    ] {
        println!("q{s:?} = {:?}", out.agent.q_values(&Obs::from(s))?);
    }
    let st = out.agent.save()?;
    let txt = st.to_string();
    let i = txt.find("kernel").unwrap_or(0);
    println!("model: {}", &txt[i..(i + 600).min(txt.len())]);
    let j = txt.find("\"noise\"").unwrap_or(0);
    println!("noise: {}", &txt[j..(j + 60).min(txt.len())]);
    let u = &out.updates;
    for r in u.iter().step_by((u.len() / 10).max(1)) {
        println!("step {} {:?}", r.step, r.metrics.values);
    }
    Ok(())
}
