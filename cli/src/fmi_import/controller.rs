//! A controller FMU (`[controller] fmu`, `[[events]] fmu`, `ballbot swap --fmu`) as a controller
//! of the protocol, in its own controller process: at each step it commands, the inputs of
//! [`CONTROLLER_INPUTS`] that the FMU has are set from the step's estimate, reference, applied
//! torques and take-over flag, `fmi3DoStep` advances it by one control period (a fixed
//! communication step, no event mode, no early return), and its outputs [`CONTROLLER_OUTPUTS`]
//! are the step's virtual torques `tau_v` (Eq. 13: the plant applies `Omega tau_v`). Its time
//! runs from 0 at the first step it commands.

use super::archive::Steppable;
use super::instance::Instance;
use super::variables::{Use, find, resolve};
use anyhow::Result;
use fmi_rs::fmi3::types::fmi3ValueReference;
use plant::FmuConfig;
use protocol::{Input, Output};
use sim::Scenario;
use sim::fmu_controller::{CONTROLLER_INPUTS, CONTROLLER_OUTPUTS};
use sim::scenario::ControllerSpec;
use sim::stages::StageError;

/// The value references of a controller FMU's signals.
#[derive(Clone, Debug)]
pub struct ControllerVariables {
    /// The index in CONTROLLER_INPUTS of each input the FMU has.
    inputs: Vec<usize>,
    /// The value reference of each of [`ControllerVariables::inputs`], in that order.
    input_refs: Vec<fmi3ValueReference>,
    /// `tau_x`, `tau_y`, `tau_z`.
    tau_v: [fmi3ValueReference; 3],
    /// The parameters to set, with their values.
    parameters: Vec<(fmi3ValueReference, f64)>,
}

impl ControllerVariables {
    /// Resolves the map of `config` in `fmu`, refusing what the run cannot use: a missing or
    /// misdeclared torque output, an input of another causality, a mapped input it does not
    /// have, an unknown parameter.
    pub fn resolve(fmu: &Steppable, config: &FmuConfig) -> Result<Self> {
        let (path, model) = (&fmu.fmu, &*fmu.model);
        let var =
            |signal: &str, usage| resolve(path, model, &config.variable_of(signal), signal, usage);
        let (mut inputs, mut input_refs) = (Vec::new(), Vec::new());
        for (i, signal) in CONTROLLER_INPUTS.iter().enumerate() {
            let mapped = config.map.values().any(|s| s == signal);
            if mapped || find(model, &config.variable_of(signal)).is_some() {
                input_refs.push(var(signal, Use::Input)?);
                inputs.push(i);
            }
        }
        let tau_v = [
            var(CONTROLLER_OUTPUTS[0], Use::Output)?,
            var(CONTROLLER_OUTPUTS[1], Use::Output)?,
            var(CONTROLLER_OUTPUTS[2], Use::Output)?,
        ];
        let mut parameters = Vec::new();
        for (name, value) in &config.parameters {
            parameters.push((resolve(path, model, name, name, Use::Parameter)?, *value));
        }
        Ok(Self { inputs, input_refs, tau_v, parameters })
    }
}

/// Refuses a controller FMU the lockstep cannot step, with the reason.
pub fn check_one(config: &FmuConfig) -> Result<()> {
    ControllerVariables::resolve(&Steppable::check(&config.path)?, config).map(drop)
}

/// Refuses, before any process starts, a scenario with a controller FMU (its first controller
/// or a scheduled swap's) that the lockstep cannot step.
pub fn check(scenario: &Scenario) -> Result<()> {
    let specs = std::iter::once(scenario.controller.first())
        .chain(scenario.events.iter().map(sim::scenario::ScheduledSwap::spec));
    for spec in specs {
        if let ControllerSpec::Fmu(config) = spec {
            check_one(&config)?;
        }
    }
    Ok(())
}

/// The values of [`CONTROLLER_INPUTS`] at a step, in that order.
fn input_values(input: &Input) -> [f64; 36] {
    let (e, r) = (&input.estimate, &input.reference);
    let taking_over = [f64::from(u8::from(input.taking_over))];
    let all = e.q.iter().chain(&e.dq).chain(&e.disturbance);
    let all = all.chain(&r.q).chain(&r.dq).chain(&r.ddq).chain(&r.tau_ff);
    let mut values = [0.0; 36];
    for (v, x) in values.iter_mut().zip(all.chain(&input.applied_tau_v).chain(&taking_over)) {
        *v = *x;
    }
    values
}

/// A controller FMU's instance, stepped once per step it commands.
pub struct FmuController {
    instance: Instance,
    variables: ControllerVariables,
    /// Steps it has commanded.
    steps: u64,
    /// The step's input values, in the order of the variables' inputs.
    inputs: Vec<f64>,
}

impl FmuController {
    /// Loads, instantiates and initialises the controller FMU of `config`.
    pub fn new(config: &FmuConfig) -> Result<Self> {
        let fmu = Steppable::check(&config.path)?;
        let variables = ControllerVariables::resolve(&fmu, config)?;
        let instance = Instance::new(&fmu, &variables.parameters)?;
        let inputs = vec![0.0; variables.inputs.len()];
        Ok(Self { instance, variables, steps: 0, inputs })
    }
}

impl protocol::Controller for FmuController {
    type Error = StageError;

    fn step(&mut self, input: &Input) -> Result<Output, StageError> {
        let fail = StageError::Fmu;
        let values = input_values(input);
        for (value, &i) in self.inputs.iter_mut().zip(&self.variables.inputs) {
            *value = values[i];
        }
        let refs = &self.variables.input_refs;
        self.instance.set(refs, &self.inputs, "fmi3SetFloat64 (inputs)").map_err(fail)?;
        let period = input.limits.period;
        self.instance.do_step(input.step, self.steps as f64 * period, period).map_err(fail)?;
        self.steps += 1;
        let mut tau_v = [0.0; 3];
        self.instance
            .get(&self.variables.tau_v, &mut tau_v, "fmi3GetFloat64 (tau_x, tau_y, tau_z)")
            .map_err(fail)?;
        Ok(Output::torques(tau_v))
    }
}
