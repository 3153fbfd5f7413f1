//! `ballbot fmu simulate X.fmu --step H --stop T [--input in.csv] --out out.csv`: runs any FMI
//! 3.0 Co-Simulation FMU alone, as fmusim does (with `fmi-rs`, from FMPy's authors): one
//! `fmi3DoStep` of `H` per output row, inputs from the CSV interpolated at each communication
//! point, every output recorded.

use super::info;
use crate::fmi_import::archive::{Unpacked, binary_entry};
use crate::fmi_import::python::load_binary;
use anyhow::{Context, Result, bail};
use fmi_rs::fmi3::LibraryKind;
use fmi_rs::model_description::fmi3::{Causality, ModelDescription};
use fmi_rs::sim::fmi3::csv::{read_csv, write_csv};
use fmi_rs::sim::fmi3::input::StaticInput;
use fmi_rs::sim::fmi3::recorder::Recorder;
use fmi_rs::sim::fmi3::{SimulationSettings, Trajectories, cs};
use std::path::PathBuf;
use std::sync::Arc;

/// Arguments of `ballbot fmu simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The FMU file (FMI 3.0, Co-Simulation).
    pub fmu: PathBuf,
    /// Communication step and output interval [s].
    #[arg(long)]
    pub step: f64,
    /// Stop time [s] (the start is 0).
    #[arg(long)]
    pub stop: f64,
    /// Inputs: a CSV file with a `time` column and one column per input variable.
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// The CSV file to write: `time` and every output.
    #[arg(long)]
    pub out: PathBuf,
}

/// Relative tolerance on time comparisons (a communication point reaching the stop time).
const TIME_TOLERANCE: f64 = 1e-9;

/// Runs `ballbot fmu simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    if !(args.step.is_finite() && args.step > 0.0 && args.stop.is_finite() && args.stop > 0.0) {
        bail!("--step {} and --stop {} must be finite and > 0", args.step, args.stop);
    }
    // Our reader first: its errors name what is wrong (not a zip, FMI 2.0, ...).
    let declaration = info::read(&args.fmu)?;
    if !declaration.interfaces.iter().any(|(name, _)| name == "CoSimulation") {
        let declared: Vec<&str> = declaration.interfaces.iter().map(|(n, _)| n.as_str()).collect();
        bail!("{} has no Co-Simulation interface (it declares {declared:?})", args.fmu.display());
    }
    let unpacked = Unpacked::new(&args.fmu)?;
    let description = unpacked.dir().join("modelDescription.xml");
    let model = Arc::new(
        ModelDescription::from_path(&description)
            .with_context(|| format!("{}: modelDescription.xml", args.fmu.display()))?,
    );
    let input = match &args.input {
        None => None,
        Some(path) => {
            let file = std::fs::File::open(path)
                .with_context(|| format!("cannot open input file {}", path.display()))?;
            let trajectories = read_csv(file, model.clone())
                .with_context(|| format!("in input file {}", path.display()))?;
            Some(Arc::new(StaticInput::new(trajectories, TIME_TOLERANCE)))
        }
    };
    let outputs: Vec<usize> = model
        .modelVariables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i)
        .collect();
    let recorder = Arc::new(Recorder::new(Trajectories::new(model.clone(), outputs)));
    let settings = SimulationSettings {
        unzipdir: unpacked.dir().to_path_buf(),
        model_description: model.clone(),
        library_kind: LibraryKind::Native,
        enable_dae: false,
        start_time: 0.0,
        stop_time: args.stop,
        visible: false,
        logging_on: false,
        set_stop_time: true,
        output_interval: args.step,
        log_time_scale: false,
        tolerance: TIME_TOLERANCE,
        set_tolerance: false,
        start_values: Vec::new(),
        log_fmi_calls: false,
        intermediate_update: false,
        input_file: args.input.clone(),
        early_return_allowed: false,
        event_mode_used: false,
        log_file: None,
        initial_fmu_state_file: None,
        final_fmu_state_file: None,
    };
    // Loaded once here so that a pythonfmu3 FMU finds libpython in the process (see
    // `fmi_import::python`); `cs::simulate` loads the same binary again.
    let identifier = model.coSimulation.as_ref().map(|cs| cs.modelIdentifier.clone());
    if let Some(identifier) = identifier {
        let binary = unpacked.dir().join(binary_entry(&identifier));
        load_binary(&binary, &args.fmu)?;
    }
    cs::simulate(&settings, input, recorder.clone())
        .with_context(|| format!("simulating {}", args.fmu.display()))?;
    let trajectories = recorder.trajectories.borrow();
    write_csv(&trajectories, &args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "wrote {}: {} rows of {} outputs",
        args.out.display(),
        trajectories.time.len(),
        trajectories.variable_indices.len()
    );
    Ok(())
}
