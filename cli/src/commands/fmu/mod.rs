//! `ballbot fmu`: the plant as an FMI 3.0 Co-Simulation FMU (`export`), what any FMU
//! declares (`info`), and any Co-Simulation FMU run alone (`simulate`).

pub mod export;
pub mod info;
pub mod simulate;

use anyhow::Result;

/// Arguments of `ballbot fmu`.
#[derive(Debug, clap::Args)]
pub struct FmuArgs {
    #[command(subcommand)]
    command: FmuCommand,
}

#[derive(Debug, clap::Subcommand)]
enum FmuCommand {
    /// Write the plant as an FMI 3.0 Co-Simulation FMU.
    Export(export::ExportArgs),
    /// Print what an FMU declares: version, interfaces, platforms, default experiment,
    /// variables.
    Info(info::InfoArgs),
    /// Run an FMI 3.0 Co-Simulation FMU alone at a fixed step, inputs from a CSV file, its
    /// outputs to a CSV file.
    Simulate(simulate::SimulateArgs),
}

/// Runs `ballbot fmu`.
pub fn run(args: &FmuArgs) -> Result<()> {
    match &args.command {
        FmuCommand::Export(args) => export::run(args),
        FmuCommand::Info(args) => info::run(args),
        FmuCommand::Simulate(args) => simulate::run(args),
    }
}
