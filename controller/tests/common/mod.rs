//! A test-only closed loop: plant + estimator + controller + a reference source at a fixed
//! control period, in the lockstep order of the co-simulation (measure, estimate with the
//! torque applied over the last period, command, integrate).

#![allow(dead_code)] // each test file uses a different part of this module

use controller::{Command, Controller, ControllerConfig, Estimate, Reference};
use estimator::{EstimateOut, Estimator, EstimatorConfig};
use model::Params;
use plant::{Plant, PlantConfig};

/// One step's record.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Time of the measurement \[s\].
    pub t: f64,
    /// True `q` at `t`.
    pub q: [f64; 5],
    /// True `q'` at `t`.
    pub dq: [f64; 5],
    /// The estimate the controller saw.
    pub est: Estimate,
    /// The reference of the step.
    pub reference: Reference,
    /// The command applied over `[t, t + T]`.
    pub cmd: Command,
}

/// The estimator's output as the controller's input.
pub fn to_estimate(e: &EstimateOut) -> Estimate {
    Estimate { q: e.q, dq: e.dq, disturbance: e.disturbance }
}

/// Plant, estimator and controller in one loop.
pub struct ClosedLoop {
    pub plant: Plant,
    pub estimator: Estimator,
    pub controller: Controller,
    pub period: f64,
    applied: [f64; 3],
    step: u64,
}

impl ClosedLoop {
    pub fn new(plant_config: PlantConfig, config: &ControllerConfig, period: f64) -> Self {
        let params = Params::default();
        Self {
            plant: Plant::new(&params, plant_config, period).expect("plant config"),
            estimator: Estimator::new(&params, &EstimatorConfig::default(), period)
                .expect("estimator config"),
            controller: Controller::new(&params, config, period).expect("controller config"),
            period,
            applied: [0.0; 3],
            step: 0,
        }
    }

    /// One lockstep step with the reference `reference`.
    pub fn step(&mut self, reference: &Reference) -> Record {
        let t = self.step as f64 * self.period;
        let state = *self.plant.state();
        let y = self.plant.measurement();
        let est = to_estimate(&self.estimator.step(&y, &self.applied).expect("estimate"));
        let cmd = self.controller.step(&est, reference).expect("command");
        self.plant.step(&cmd.tau_v).expect("plant step");
        self.applied = cmd.tau_v;
        self.step += 1;
        Record { t, q: state.q.into(), dq: state.dq.into(), est, reference: *reference, cmd }
    }

    /// Runs `seconds` with the reference `reference(t)`.
    pub fn run(&mut self, seconds: f64, reference: impl Fn(f64) -> Reference) -> Vec<Record> {
        let steps = (seconds / self.period).round() as usize;
        (0..steps).map(|k| self.step(&reference(k as f64 * self.period))).collect()
    }
}

/// A controller config for `law` with everything else at the defaults.
pub fn config(law: controller::Law) -> ControllerConfig {
    ControllerConfig { law, ..ControllerConfig::default() }
}

/// Largest true tilt from vertical `sqrt(phi_x^2 + phi_y^2)` over the records.
pub fn max_tilt(records: &[Record]) -> f64 {
    records.iter().map(|r| r.q[2].hypot(r.q[3])).fold(0.0, f64::max)
}
