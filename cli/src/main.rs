//! `ballbot`: the command-line interface of the ballbot co-simulation.

use clap::{Parser, Subcommand};
use cli::commands;
use std::process::ExitCode;

/// Ballbot co-simulation: plant, estimator, controller and planner as separate processes in
/// lockstep, recorded to MCAP and shown in Rerun.
#[derive(Debug, Parser)]
#[command(name = "ballbot", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario (default: scenarios/rest_to_rest.toml as separate processes).
    Run(commands::run::RunArgs),
    /// Run a scenario once per controller and write the paper's table and figures.
    Compare(commands::compare::CompareArgs),
    /// Run many varied copies of a scenario in parallel and report the metrics' distribution.
    Sweep(commands::sweep::SweepCommand),
    /// Plan a scenario's time-optimal reference; print the time and its optimality certificate.
    Plan(commands::plan::PlanArgs),
    /// Regenerate every published result (README's generated section, docs/results.md), or
    /// check with --check that they are what the code produces.
    Results(commands::results::ResultsArgs),
    /// Show a recorded run in Rerun (or save the view as .rrd) from its MCAP file.
    Replay(commands::replay::ReplayArgs),
    /// Hot-swap the controller of a live run (its id is printed by `ballbot run`): to a
    /// built-in law, an external program, or an attached standby.
    Swap(commands::swap::SwapArgs),
    /// List the processes of a live run: role, instance, pid, state, controller.
    Ps(commands::swap::PsArgs),
    /// Print the model (M, N, J, q'', energy, planar models, S1, S2, LQR gain) at a state as JSON.
    Model(commands::model::ModelArgs),
    /// FMI 3.0: export the plant as a Co-Simulation FMU, or print what an FMU declares.
    Fmu(commands::fmu::FmuArgs),
    /// Run one component process of a run (started by `ballbot run`).
    #[command(hide = true)]
    Node(commands::node::NodeArgs),
    /// Carry a remote controller's steps (started by `ballbot run --listen`).
    #[command(hide = true)]
    RemoteProxy(commands::remote::RemoteProxyArgs),
}

/// `ballbot` without a subcommand is `ballbot run` with its defaults.
#[derive(Debug, Parser)]
struct DefaultRun {
    #[command(flatten)]
    args: commands::run::RunArgs,
}

fn main() -> ExitCode {
    // The start of `ballbot run`'s start-up time (`summary.json`'s `startup_s`).
    commands::run::mark_command_start();
    // iceoryx2 reads its configuration on first use and warns at its default log level when no
    // config file exists ("No config file was loaded, a config with default values will be
    // used."). That first use may precede any `Bus::open` (which lowers the level itself), e.g.
    // the supervisor's stale-node cleanup or `ballbot ps`, so lower it here, for every command
    // and component process: errors only, unless IOX2_LOG_LEVEL says otherwise.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let cli = Cli::parse();
    if !matches!(cli.command, Some(Command::Node(_))) {
        stdout_closed_ends_quietly();
    }
    let command =
        cli.command.unwrap_or_else(|| Command::Run(DefaultRun::parse_from(["ballbot"]).args));
    let result = match &command {
        Command::Run(args) => commands::run::run(args).map(|_| ()),
        Command::Compare(args) => commands::compare::run(args).map(|_| ()),
        Command::Sweep(args) => commands::sweep::run_command(args),
        Command::Plan(args) => commands::plan::run(args),
        Command::Replay(args) => commands::replay::run(args).map(|_| ()),
        Command::Results(args) => commands::results::run(args),
        Command::Swap(args) => commands::swap::run(args).map(|_| ()),
        Command::Ps(args) => commands::swap::ps(args).map(|_| ()),
        Command::Model(args) => commands::model::run(args),
        Command::Fmu(args) => commands::fmu::run(args),
        Command::Node(args) => commands::node::run(args),
        Command::RemoteProxy(args) => commands::remote::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", commands::error_text(&err));
            ExitCode::from(2)
        }
    }
}

/// A closed stdout (`ballbot run ... | head -1`) ends the command as it ends `cat` or `seq`:
/// by SIGPIPE, quietly, instead of a panic in `println!` on the broken pipe. Rust ignores
/// SIGPIPE by default; the component processes (`ballbot node`) keep that, so that a closed
/// stdout never ends a component.
fn stdout_closed_ends_quietly() {
    // SAFETY: setting a signal's disposition to its default has no preconditions.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
}
