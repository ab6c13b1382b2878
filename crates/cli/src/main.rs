//! `gprl`: Gaussian processes for reinforcement learning and control, from the command line.
//!
//! The CLI is thin: it parses arguments, calls the library crates, shows progress and writes
//! results. Every command takes `--json` and then prints one JSON summary object as the last line
//! of stdout; errors are one readable line on stderr and a non-zero exit.

mod commands;
mod data;
mod error_line;
mod interrupt;
mod output;

use clap::{Parser, Subcommand};

use crate::error_line::{json_error, one_line};
use crate::output::Out;

/// Gaussian processes for reinforcement learning and control.
#[derive(Parser, Debug)]
#[command(
    name = "gprl",
    version,
    about,
    long_about = None,
    after_help = "Exit status: 0 on success; 1 when gprl refuses the input (a value out of range, \
                  a file it cannot read or must not overwrite, a size over the memory limit) or \
                  a run fails; 2 when the command line itself cannot be parsed (unknown flag, \
                  missing or malformed value); 130 when interrupted (Ctrl-C, SIGTERM: train and \
                  compare stop at the next step and say what they kept, other commands stop at \
                  once and remove their unfinished files; a second Ctrl-C stops at once). Every error is one line on stderr starting with \
                  'error: '; with --json the last line of stdout is also {\"error\": \"...\"}."
)]
struct Cli {
    /// Print exactly one JSON summary object as the last line of stdout.
    #[arg(long, global = true)]
    json: bool,
    /// No progress bars or human-readable text.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Gaussian-process models: fit and predict on CSV data, built-in experiments.
    #[command(subcommand)]
    Gp(commands::gp::GpCommand),
    /// Environments: list, roll out, render.
    #[command(subcommand)]
    Env(commands::env::EnvCommand),
    /// Black-box optimisation by Monte Carlo posterior policy iteration (CEM ... LBPS).
    Optimize(commands::control::OptimizeArgs),
    /// Model predictive control with GP action priors on an environment.
    Plan(commands::control::PlanArgs),
    /// Train an agent from a preset or config file; writes a run folder.
    Train(commands::rl::TrainArgs),
    /// Evaluate a trained run.
    Eval(commands::rl::EvalArgs),
    /// List the built-in presets.
    Presets,
    /// Run a comparison suite and write its table, JSON and plots.
    Compare(commands::compare::CompareArgs),
    /// Imitation learning: the tabular CSIL experiment (--tabular) and its baselines; continuous
    /// CSIL, BC and IQ-Learn from demonstrations (--method).
    Imitate(commands::imitate::ImitateArgs),
    /// Model-based RL: a Bayesian dynamics model (SIM2GP, NLM, GP, ensemble, ...) refitted every
    /// episode and planned on by MPC, posterior sampling RL by default.
    Mbrl(commands::mbrl::MbrlArgs),
    /// Sweeps: preset x seed x hyperparameter runs from a TOML file, resumable, locally or on Ray.
    #[command(subcommand)]
    Sweep(commands::sweep::SweepCommand),
    /// Demonstrations for continuous imitation: record them from an expert.
    #[command(subcommand)]
    Demos(commands::demos::DemosCommand),
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion)
                || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            {
                e.exit();
            }
            // One readable line (clap's first), then the usual exit code for usage errors.
            let text = e.render().to_string();
            let head = text.split("Usage:").next().unwrap_or("invalid arguments");
            let words: Vec<&str> = head.split_whitespace().collect();
            let line = words.join(" ");
            let line = line
                .trim_start_matches("error: ")
                .trim_end_matches(" For more information, try '--help'.");
            eprintln!("error: {line} (see gprl --help)");
            // The parse failed, so look for --json by hand (before any `--`).
            let json = std::env::args()
                .skip(1)
                .take_while(|a| a != "--")
                .any(|a| a == "--json");
            json_error(json, line);
            std::process::exit(2);
        }
    };
    let out = Out {
        json: cli.json,
        quiet: cli.quiet,
    };
    interrupt::install(cli.quiet, cli.json);
    let result = match cli.command {
        None => commands::default::run(out),
        Some(Command::Gp(c)) => commands::gp::run(c, out),
        Some(Command::Env(c)) => commands::env::run(c, out),
        Some(Command::Optimize(a)) => commands::control::run_optimize(a, out),
        Some(Command::Plan(a)) => commands::control::run_plan(a, out),
        Some(Command::Compare(a)) => commands::compare::run(a, out),
        Some(Command::Train(a)) => commands::rl::run_train(a, out),
        Some(Command::Eval(a)) => commands::rl::run_eval(a, out),
        Some(Command::Presets) => commands::rl::run_presets(out),
        Some(Command::Imitate(a)) => commands::imitate::run(a, out),
        Some(Command::Mbrl(a)) => commands::mbrl::run(a, out),
        Some(Command::Sweep(c)) => commands::sweep::run(c, out),
        Some(Command::Demos(c)) => commands::demos::run(c, out),
    };
    interrupt::hold_if_exiting();
    if let Err(e) = result {
        // One readable line: the error and its causes, joined.
        let msg = one_line(&e);
        eprintln!("error: {msg}");
        json_error(out.json, &msg);
        let interrupted = e.downcast_ref::<interrupt::Interrupted>().is_some();
        std::process::exit(if interrupted || interrupt::requested() {
            interrupt::EXIT_INTERRUPTED
        } else {
            1
        });
    }
    if interrupt::requested() {
        // A command that took the stop flag and still finished: say so, with the status of an
        // interrupt (a calling script stops too).
        let msg = "interrupted: the stop came after the work was done; everything was written";
        eprintln!("error: {msg}");
        json_error(out.json, msg);
        std::process::exit(interrupt::EXIT_INTERRUPTED);
    }
}
