//! `bus-echo <run-id> <instance> <mode>`: the smallest node processes built on
//! [`bus::run_node`], used by the bus's tests and benchmark and as a template for a component's
//! process. Prints how the node loop ended (`exit: Stopped` etc.) and exits with 0, or prints
//! the error and exits with 1 (2 for bad arguments).
//!
//! Modes:
//! - `plant`: on Tick k, publishes Measurement k with `y[0..3] = tau_v`, `y[3] = k`.
//! - `controller`: on Estimate k and Reference k, publishes Command k with
//!   `tau_v = [q_hat[0], q_ref[0], q_hat[0] - q_ref[0]]`.
//! - `hold`: joins the run as its supervisor and sleeps until killed (a stand-in supervisor).

use std::convert::Infallible;
use std::process::ExitCode;

use bus::samples::{Command, Estimate, InstanceId, Measurement, Reference, Tick};
use bus::{Bus, Component, NodeError, NodeExit, RunId, SUPERVISOR_ROLE, run_node};

/// Echoes each tick's torques into a measurement.
struct EchoPlant;

impl Component for EchoPlant {
    type Inputs = (Tick,);
    type Outputs = (Measurement,);
    type Error = Infallible;
    fn step(&mut self, (tick,): (Tick,)) -> Result<(Measurement,), Infallible> {
        let [a, b, c] = tick.tau_v;
        let y = [a, b, c, tick.header.step as f64, 0.0];
        Ok((Measurement { y, applied_tau_v: tick.tau_v, ..Measurement::default() },))
    }
}

/// Combines each step's estimate and reference into a command.
struct EchoController;

impl Component for EchoController {
    type Inputs = (Estimate, Reference);
    type Outputs = (Command,);
    type Error = Infallible;
    fn step(&mut self, (est, reference): (Estimate, Reference)) -> Result<(Command,), Infallible> {
        let tau_v = [est.q[0], reference.q[0], est.q[0] - reference.q[0]];
        Ok((Command { tau_v, ..Command::default() },))
    }
}

/// What the process does.
enum Mode {
    Plant,
    Controller,
    Hold,
}

fn parse(args: &[String]) -> Result<(RunId, InstanceId, Mode), String> {
    let [run, instance, mode] = args else {
        return Err("expected 3 arguments".into());
    };
    let run = RunId::new(run).map_err(|e| e.to_string())?;
    let instance = instance
        .parse()
        .map_err(|_| format!("instance {instance:?} is not an instance id (a u64)"))?;
    let mode = match mode.as_str() {
        "plant" => Mode::Plant,
        "controller" => Mode::Controller,
        "hold" => Mode::Hold,
        other => return Err(format!("unknown mode {other:?}")),
    };
    Ok((run, instance, mode))
}

fn run(run: &RunId, instance: InstanceId, mode: Mode) -> Result<NodeExit, NodeError<Infallible>> {
    match mode {
        Mode::Plant => run_node(&Bus::open(run, "plant", instance)?, &mut EchoPlant),
        Mode::Controller => run_node(&Bus::open(run, "controller", instance)?, &mut EchoController),
        Mode::Hold => {
            let _bus = Bus::open(run, SUPERVISOR_ROLE, instance)?;
            loop {
                std::thread::park();
            }
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (run_id, instance, mode) = match parse(&args) {
        Ok(parsed) => parsed,
        Err(e) => {
            eprintln!("bus-echo: {e}\nusage: bus-echo <run-id> <instance> plant|controller|hold");
            return ExitCode::from(2);
        }
    };
    match run(&run_id, instance, mode) {
        Ok(exit) => {
            println!("exit: {exit:?}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bus-echo: {e}");
            ExitCode::FAILURE
        }
    }
}
