//! What the supervisor keeps so that a step can go on without a dead or late component: the
//! history of every tick and measurement (to bring a restarted plant or estimator back to the
//! exact state it died in, see `catch_up`), a standby estimator and the planned reference.
//!
//! The standby estimator is the same deterministic [`EstimatorStage`] as the estimator process,
//! fed the same measurements, so its estimate of step `k` is bit for bit the one the process
//! would have published. It is lazy: it runs only when an estimate is missing, first catching up
//! on the measurements since it last ran, so a run without faults pays nothing for it but the
//! history (about 150 bytes per step).

use bus::samples::{Estimate, Header, Measurement, Reference, Tick};
use sim::InstanceId;
use sim::Scenario;
use sim::stages::{EstimatorStage, PlannerStage, StageError};

/// The supervisor's standby stages and the run's input history.
#[derive(Debug)]
pub struct Standby {
    planner: PlannerStage,
    estimator: EstimatorStage,
    estimated: u64,
    last: Option<Estimate>,
    ticks: Vec<Tick>,
    measurements: Vec<Measurement>,
}

/// A standby sample says it came from the supervisor.
fn from_supervisor(h: Header) -> Header {
    Header { sender: InstanceId::SUPERVISOR, ..h }
}

impl Standby {
    /// Standby stages for `scenario`, with the planner stage the supervisor planned.
    pub fn new(scenario: &Scenario, planner: PlannerStage) -> Result<Self, StageError> {
        Ok(Self {
            planner,
            estimator: EstimatorStage::new(scenario)?,
            estimated: 0,
            last: None,
            ticks: Vec::new(),
            measurements: Vec::new(),
        })
    }

    /// Appends the tick of the next step.
    pub fn push_tick(&mut self, tick: Tick) {
        debug_assert_eq!(tick.header.step, self.ticks.len() as u64);
        self.ticks.push(tick);
    }

    /// Appends the measurement of the next step.
    pub fn push_measurement(&mut self, m: Measurement) {
        debug_assert_eq!(m.header.step, self.measurements.len() as u64);
        self.measurements.push(m);
    }

    /// Every tick so far, from step 0.
    pub fn ticks(&self) -> &[Tick] {
        &self.ticks
    }

    /// Every measurement so far, from step 0.
    pub fn measurements(&self) -> &[Measurement] {
        &self.measurements
    }

    /// The reference of step `k`, sent as the supervisor.
    pub fn reference(&mut self, k: u64) -> Reference {
        let r = self.planner.at_step(k);
        // Its replanning cycles catch up on the planner process's, whose timings are logged.
        self.planner.take_timings();
        Reference { header: from_supervisor(r.header), ..r }
    }

    /// The estimate of step `k` (whose measurement must be in the history), sent as the
    /// supervisor.
    pub fn estimate(&mut self, k: u64) -> Result<Estimate, StageError> {
        while self.estimated <= k {
            let Some(m) = self.measurements.get(self.estimated as usize) else {
                return Err(StageError::OutOfStep { expected: self.estimated, got: k });
            };
            self.last = Some(self.estimator.on_measurement(m)?);
            self.estimated += 1;
        }
        match self.last {
            Some(e) if e.header.step == k => {
                Ok(Estimate { header: from_supervisor(e.header), ..e })
            }
            _ => Err(StageError::OutOfStep { expected: self.estimated, got: k }),
        }
    }
}
