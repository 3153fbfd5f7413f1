//! The plant stage with an FMU (`[plant] fmu`): at step `k > 0` it sets the wheel torques of
//! the tick's command (`tau = Omega tau_v`, Eq. 13) and the push acting at `t_{k-1}`, calls
//! `fmi3DoStep(t_{k-1}, control period)` (a fixed communication step, no event mode, no early
//! return) and reads the state; the measurement and the truth of step `k` are made from that
//! state exactly as the built-in plant stage makes them (same sensor, same disturbance terms of
//! the scenario's model), so the exported plant FMU gives the native plant's samples bit for bit.

use super::archive::Steppable;
use super::instance::Instance;
use super::variables::{Use, find, resolve};

use anyhow::{Result, bail};
use bus::samples::{InstanceId, Measurement, PlantTruth, Tick};
use fmi_rs::fmi3::types::fmi3ValueReference;
use model::eom::{Dynamics, State};
use model::omega::omega;
use nalgebra::{Matrix3, Vector3, Vector5};
use plant::fmu_config::{PLANT_INPUTS, PLANT_OUTPUTS};
use plant::{FmuConfig, PlantConfig, PlantError, Sensor};
use sim::Scenario;
use sim::stages::{StageError, TrueState, header, truth};
use std::path::Path;

/// The value references of the plant's signals in an FMU.
#[derive(Clone, Debug)]
pub struct PlantVariables {
    /// `tau_1`, `tau_2`, `tau_3`.
    tau: [fmi3ValueReference; 3],
    /// `push_x`, `push_y`, `push_z`, if the FMU has a push input.
    push: Option<[fmi3ValueReference; 3]>,
    /// `x`, ..., `dphi_z`.
    state: [fmi3ValueReference; 10],
    /// `energy`, if the FMU has it (else the scenario's model gives it).
    energy: Option<fmi3ValueReference>,
    /// The parameters to set, with their values.
    parameters: Vec<(fmi3ValueReference, f64)>,
    /// The state outputs whose start values the scenario's initial state sets.
    start: Vec<(fmi3ValueReference, f64)>,
}

impl PlantVariables {
    /// Resolves the map of `config` in `fmu`, refusing what the run cannot use: a missing
    /// torque input or state output, pushes without a push input, a nonzero initial state for
    /// an output without a settable start value, an unknown parameter.
    pub fn resolve(fmu: &Steppable, config: &FmuConfig, plant: &PlantConfig) -> Result<Self> {
        let (path, model) = (&fmu.fmu, &*fmu.model);
        let var =
            |signal: &str, usage| resolve(path, model, &config.variable_of(signal), signal, usage);
        let present = |signal: &str| find(model, &config.variable_of(signal)).is_some();
        let tau = [
            var(PLANT_INPUTS[0], Use::Input)?,
            var(PLANT_INPUTS[1], Use::Input)?,
            var(PLANT_INPUTS[2], Use::Input)?,
        ];
        let push = if PLANT_INPUTS[3..].iter().any(|s| present(s)) || !plant.pushes.is_empty() {
            let p = |i: usize| var(PLANT_INPUTS[3 + i], Use::Input);
            Some([p(0)?, p(1)?, p(2)?])
        } else {
            None
        };
        let mut state = [0; 10];
        for (i, signal) in PLANT_OUTPUTS[..10].iter().enumerate() {
            state[i] = var(signal, Use::Output)?;
        }
        let energy = if present("energy") { Some(var("energy", Use::Output)?) } else { None };
        let mut parameters = Vec::new();
        for (name, value) in &config.parameters {
            parameters.push((resolve(path, model, name, name, Use::Parameter)?, *value));
        }
        let initial: Vec<f64> = plant.initial_q.iter().chain(&plant.initial_dq).copied().collect();
        let mut start = Vec::new();
        for (i, signal) in PLANT_OUTPUTS[..10].iter().enumerate() {
            let name = config.variable_of(signal);
            let settable = find(model, &name).is_some_and(|v| v.variableType.start().is_some());
            if settable {
                start.push((state[i], initial[i]));
            } else if initial[i] != 0.0 {
                bail!(
                    "the FMU {}'s output `{name}` has no start value, so the scenario's initial \
                     {signal} = {} cannot be set",
                    path.display(),
                    initial[i]
                );
            }
        }
        Ok(Self { tau, push, state, energy, parameters, start })
    }
}

/// Refuses, before any process starts, a scenario whose FMU plant the lockstep cannot step.
pub fn check(scenario: &Scenario) -> Result<()> {
    if let Some(config) = &scenario.plant.fmu {
        let fmu = Steppable::check(&config.path)?;
        PlantVariables::resolve(&fmu, config, &scenario.plant)?;
    }
    Ok(())
}

/// The plant stage around an FMU (see the module documentation).
pub struct FmuPlantStage {
    instance: Instance,
    variables: PlantVariables,
    /// The scenario's model: `Omega` (Eq. 13) and the truth's disturbance terms.
    dynamics: Dynamics,
    omega: Matrix3<f64>,
    config: PlantConfig,
    sensor: Sensor,
    period: f64,
    /// Steps integrated so far.
    step: u64,
    state: State,
    tau: Vector3<f64>,
    push: Vector3<f64>,
}

impl FmuPlantStage {
    /// Loads, instantiates and initialises the scenario's FMU plant at its initial state.
    pub fn new(scenario: &Scenario) -> Result<Self> {
        let Some(config) = &scenario.plant.fmu else {
            bail!("the scenario's plant has no FMU");
        };
        let fmu = Steppable::check(&config.path)?;
        let variables = PlantVariables::resolve(&fmu, config, &scenario.plant)?;
        let values: Vec<_> = variables.parameters.iter().chain(&variables.start).copied().collect();
        let mut stage = Self {
            instance: Instance::new(&fmu, &values)?,
            dynamics: Dynamics::new(&scenario.params),
            omega: omega(&scenario.params),
            config: scenario.plant.clone(),
            sensor: Sensor::new(scenario.plant.noise.clone(), scenario.plant.quantization),
            period: scenario.control_period_s,
            step: 0,
            state: State { q: Vector5::zeros(), dq: Vector5::zeros() },
            tau: Vector3::zeros(),
            push: Vector3::zeros(),
            variables,
        };
        stage.read_state().map_err(anyhow::Error::msg)?;
        Ok(stage)
    }

    fn read_state(&mut self) -> Result<(), String> {
        let mut x = [0.0; 10];
        self.instance.get(&self.variables.state, &mut x, "fmi3GetFloat64 (the state)")?;
        self.state =
            State { q: Vector5::from_fn(|i, _| x[i]), dq: Vector5::from_fn(|i, _| x[i + 5]) };
        Ok(())
    }

    fn energy(&self) -> Result<f64, String> {
        let Some(reference) = self.variables.energy else {
            return Ok(self.dynamics.energy(&self.state));
        };
        let mut energy = [0.0];
        self.instance.get(&[reference], &mut energy, "fmi3GetFloat64 (energy)")?;
        Ok(energy[0])
    }

    /// One communication step from `t_{k-1}` with the wheel torques of `tau_v`.
    fn do_step(&mut self, k: u64, tau_v: &[f64; 3]) -> Result<(), StageError> {
        if tau_v.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NonFiniteTorque(*tau_v, self.step).into());
        }
        let fail = StageError::Fmu;
        let tau = self.omega * Vector3::from(*tau_v);
        let t0 = self.step as f64 * self.period;
        // The torques, then the push when the FMU takes one.
        let (mut refs, mut values) = ([0; 6], [0.0; 6]);
        refs[..3].copy_from_slice(&self.variables.tau);
        values[..3].copy_from_slice(tau.as_slice());
        let count = match self.variables.push {
            Some(push) => {
                refs[3..].copy_from_slice(&push);
                values[3..].copy_from_slice(self.config.push_force_at(t0).as_slice());
                6
            }
            None => 3,
        };
        let (refs, values) = (&refs[..count], &values[..count]);
        self.instance.set(refs, values, "fmi3SetFloat64 (inputs)").map_err(fail)?;
        self.instance.do_step(k, t0, self.period).map_err(fail)?;
        self.read_state().map_err(fail)?;
        if self.state.q.iter().chain(self.state.dq.iter()).any(|v| !v.is_finite()) {
            return Err(fail(format!(
                "the FMU {}'s state is not finite at step {k}",
                self.fmu().display()
            )));
        }
        self.step += 1;
        self.tau = tau;
        self.push = self.config.push_force_at(self.step as f64 * self.period);
        Ok(())
    }

    /// Step `k`: as `sim::stages::PlantStage::on_tick`, with the FMU integrating.
    pub fn on_tick(&mut self, tick: &Tick) -> Result<(Measurement, PlantTruth), StageError> {
        let k = tick.header.step;
        if k != self.step + u64::from(k > 0) {
            return Err(StageError::OutOfStep { expected: self.step + 1, got: k });
        }
        if k > 0 {
            self.do_step(k, &tick.tau_v)?;
        }
        let h = header(k, self.period, InstanceId::PLANT);
        let applied = if k > 0 { tick.tau_v } else { [0.0; 3] };
        let measurement =
            Measurement { header: h, y: self.sensor.read(&self.state.q), applied_tau_v: applied };
        let energy = self.energy().map_err(StageError::Fmu)?;
        let terms = self.dynamics.terms(&self.state);
        let (state, tau, push) = (&self.state, &self.tau, &self.push);
        let sampled = TrueState { state, terms: &terms, tau, push, energy };
        let t = self.step as f64 * self.period;
        Ok((measurement, truth(h, &self.dynamics, &self.config, &sampled, t, &applied)))
    }

    /// The FMU file.
    pub fn fmu(&self) -> &Path {
        self.instance.fmu()
    }
}
