//! `ballbot fmu`: the plant as an FMI 3.0 Co-Simulation FMU (`export`) and what any FMU
//! declares (`info`).

pub mod export;
pub mod info;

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
}

/// Runs `ballbot fmu`.
pub fn run(args: &FmuArgs) -> Result<()> {
    match &args.command {
        FmuCommand::Export(args) => export::run(args),
        FmuCommand::Info(args) => info::run(args),
    }
}
