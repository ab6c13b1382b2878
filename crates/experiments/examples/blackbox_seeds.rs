//! Many-seed view of the black-box suite (reference setting: d = 5, K = 100, 50 iterations,
//! start N(1, 0.5 I)): for each function × method, over seeds `0..N`, the median of the final
//! cost f(μ) − f*, of the reference code's logged figure (mean cost of the last iteration's
//! samples), the fraction of seeds below the thresholds, and the medians of the
//! consecutive 5-seed blocks. Compare with `tools/mcppi_ref/run_ref.py --seeds N` (the reference
//! code itself). Writes JSON to the path given as the second argument.
//!
//! `cargo run --release -p gprl-experiments --example blackbox_seeds -- 100 runs/blackbox-seeds.json`

use gprl_control::blackbox::{optimize, OptimizeConfig, TestFunction};
use gprl_control::Method;
use rayon::prelude::*;

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(100);
    let out = args.get(2).cloned();
    let functions = [
        (TestFunction::Rosenbrock, 0.05),
        (TestFunction::Rastrigin, 5.0),
    ];
    let methods = [Method::Cem, Method::Reps, Method::Lbps, Method::Essps];
    let mut rows = Vec::new();
    for (f, thr) in functions {
        for m in methods {
            let runs: Vec<(f64, f64)> = (0..seeds)
                .into_par_iter()
                .map(|s| {
                    let r = optimize(&OptimizeConfig::new(f, m, s)).expect("valid config");
                    (r.final_cost, r.final_mean_sample_cost)
                })
                .collect();
            let finals: Vec<f64> = runs.iter().map(|r| r.0).collect();
            let sample_means: Vec<f64> = runs.iter().map(|r| r.1).collect();
            let blocks: Vec<f64> = finals.chunks_exact(5).map(median).collect();
            let frac = |v: &[f64]| v.iter().filter(|c| **c < thr).count() as f64 / v.len() as f64;
            println!(
                "{:15} {:6} median f(mu) {:.4}  median last-iter sample mean {:.4}  \
                 seeds < {thr}: {:.2}  5-seed blocks with median < {thr}: {:.2}  first 5: {:?}",
                f.name(),
                m.name(),
                median(&finals),
                median(&sample_means),
                frac(&finals),
                frac(&blocks),
                finals[..5.min(finals.len())]
                    .iter()
                    .map(|c| (c * 1e4).round() / 1e4)
                    .collect::<Vec<_>>()
            );
            rows.push(serde_json::json!({
                "function": f.name(), "method": m.name(), "threshold": thr,
                "median_final_cost": median(&finals),
                "median_final_mean_sample_cost": median(&sample_means),
                "fraction_below": frac(&finals),
                "fraction_of_5_seed_blocks_below": frac(&blocks),
                "final_costs": finals, "final_mean_sample_costs": sample_means,
            }));
        }
    }
    if let Some(p) = out {
        if let Some(dir) = std::path::Path::new(&p).parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(
            &p,
            serde_json::to_string(&serde_json::json!({ "seeds": seeds, "rows": rows }))?,
        )?;
    }
    Ok(())
}
