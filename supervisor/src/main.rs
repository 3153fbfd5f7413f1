//! `ballbot`: the command-line interface of the ballbot co-simulation.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use supervisor::commands;

/// Ballbot co-simulation: plant, estimator, controller and planner as separate processes in
/// lockstep, recorded to MCAP and shown in Rerun.
#[derive(Debug, Parser)]
#[command(name = "ballbot", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the model (M, N, J, q'', energy, planar models, S1, S2, LQR gain) at a state as JSON.
    Model(commands::model::ModelArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Model(args) => commands::model::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
