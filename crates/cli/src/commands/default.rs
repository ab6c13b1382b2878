//! `gprl` with no arguments: a short, real default run, then what to try next.

use std::path::Path;

use anyhow::Result;

use crate::output::Out;

/// Run the default job: the step-function experiment of the GP value-RL thesis (appendix B.5),
/// about ten seconds on two cores.
pub fn run(out: Out) -> Result<()> {
    let dir = Path::new("runs/step-function");
    let (res, figures) = super::step_function::run_experiment(dir, 0, out)?;
    super::step_function::report(&res, &figures, dir, out)?;
    if !out.json {
        println!();
        println!("Next, try:");
        println!(
            "  gprl env list                                   # Gymnasium-faithful environments"
        );
        println!("  gprl env render --env LunarLander-v3 --policy heuristic --out lander.gif");
        println!("  gprl gp fit --data train.csv --target y --model svgp --out model.json");
        println!("  gprl optimize --function rosenbrock --method lbps --seeds 5");
        println!("  gprl plan --env Pendulum-v1 --method lbps --prior gp-se --episodes 3 --render pendulum.gif");
        println!("  gprl compare --suite blackbox                    # writes a table and plots");
        println!("  gprl --help");
    }
    Ok(())
}
