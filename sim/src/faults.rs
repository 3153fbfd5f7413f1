//! Faults injected into a run's components at given steps (the scenario's `[[faults]]`), to
//! test what the lockstep does with them:
//!
//! ```toml
//! [[faults]]
//! step = 300
//! kind = "error"        # the controller's step returns an error (its process fails)
//! [[faults]]
//! step = 400
//! kind = "slow"         # the step takes `ms` longer (past the step deadline, a deadline miss)
//! ms = 150.0
//! [[faults]]
//! step = 500
//! kind = "nan"          # the command's torques are NaN (refused by the gate)
//! [[faults]]
//! role = "estimator"    # any role may be slow; `last_step` makes a fault last
//! step = 1970
//! last_step = 2000
//! kind = "slow"
//! ms = 80.0
//! [[faults]]
//! step = 0
//! kind = "slow-start"   # every controller process takes `ms` to join
//! ms = 50.0
//! ```
//!
//! Faults of the controller (`error`, `slow`, `nan`) act the same in both runners (a fault
//! applies to whichever built-in controller instance computes that step; an external
//! controller is the user's to make fail). Faults of the other roles and slow starts concern
//! processes, so only a multi-process run has them: the in-process runner refuses a scenario
//! that asks for one.

use crate::stages::{HostedController, StageError};
use samples::{Command, Estimate, Reference};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// What goes wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The controller's step returns an error ([`StageError::Injected`]).
    Error,
    /// The step takes [`InjectedFault::ms`] longer.
    Slow,
    /// The command's `tau_v` and `tau` are NaN.
    Nan,
    /// Every controller process of the run takes [`InjectedFault::ms`] after joining the bus
    /// before it subscribes (the lockstep runs on meanwhile); written with `step = 0`.
    SlowStart,
}

/// The component a fault is injected into.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultRole {
    /// The plant.
    Plant,
    /// The estimator.
    Estimator,
    /// The planner.
    Planner,
    /// The controller computing the step.
    #[default]
    Controller,
}

/// One injected fault.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InjectedFault {
    /// The component (the controller when absent).
    #[serde(default)]
    pub role: FaultRole,
    /// The (first) step that goes wrong.
    pub step: u64,
    /// The last step that goes wrong (`step` alone when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_step: Option<u64>,
    /// How.
    pub kind: FaultKind,
    /// `slow` and `slow-start`: how much longer \[ms\].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ms: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl InjectedFault {
    /// Checks the fault (`faults[i]` in messages).
    pub fn validate(&self, i: usize) -> Result<(), String> {
        let timed = matches!(self.kind, FaultKind::Slow | FaultKind::SlowStart);
        if timed {
            crate::scenario::within_an_hour(&format!("faults[{i}].ms"), self.ms)?;
        }
        if !timed && self.ms != 0.0 {
            return Err(format!("faults[{i}]: ms is for the slow kinds only"));
        }
        if self.role != FaultRole::Controller && self.kind != FaultKind::Slow {
            return Err(format!("faults[{i}]: a {:?} can only be slow", self.role));
        }
        if self.kind == FaultKind::SlowStart && (self.step != 0 || self.last_step.is_some()) {
            return Err(format!("faults[{i}]: a slow start is for every controller: step = 0"));
        }
        if self.last_step.is_some_and(|l| l < self.step) {
            return Err(format!("faults[{i}]: last_step must be >= step = {}", self.step));
        }
        Ok(())
    }

    /// Whether it hits `role` at `step`.
    pub fn hits(&self, role: FaultRole, step: u64) -> bool {
        self.role == role && (self.step..=self.last_step.unwrap_or(self.step)).contains(&step)
    }

    /// Whether only a multi-process run can have it (see the module documentation).
    pub fn needs_processes(&self) -> bool {
        self.role != FaultRole::Controller || self.kind == FaultKind::SlowStart
    }
}

/// How much longer the slow faults of `role` make `step` \[ms\] (0 for none): what the
/// in-process runner compares with the step deadline, in simulated terms.
pub fn delay_ms(faults: &[InjectedFault], role: FaultRole, step: u64) -> f64 {
    faults.iter().filter(|f| f.kind == FaultKind::Slow && f.hits(role, step)).map(|f| f.ms).sum()
}

/// Sleeps as long as the slow faults of `role` at `step` ask.
pub fn slow_down(faults: &[InjectedFault], role: FaultRole, step: u64) {
    std::thread::sleep(delay(delay_ms(faults, role, step)));
}

/// How long a controller process waits after joining the bus.
pub fn start_delay(faults: &[InjectedFault]) -> Duration {
    delay(faults.iter().filter(|f| f.kind == FaultKind::SlowStart).map(|f| f.ms).sum())
}

/// `ms` milliseconds; a validated scenario's delays lie in `(0, MAX_MS]` each, and anything
/// else is clamped into `[0, MAX_MS]` (NaN: no delay).
fn delay(ms: f64) -> Duration {
    crate::scenario::ms_duration(ms.clamp(0.0, crate::scenario::MAX_MS)).unwrap_or_default()
}

/// The controller's step at `step` with the faults of `faults` applied: failed instead of
/// computing, or with NaN torques in its command. A slow fault is the caller's to apply
/// ([`slow_down`] in a process, [`delay_ms`] against the deadline in process).
pub fn controller_step(
    stage: &mut dyn HostedController,
    faults: &[InjectedFault],
    step: u64,
    estimate: &Estimate,
    reference: &Reference,
    applied: &[f64; 3],
) -> Result<Command, StageError> {
    let mut nan = false;
    for fault in faults.iter().filter(|f| f.hits(FaultRole::Controller, step)) {
        match fault.kind {
            FaultKind::Error => return Err(StageError::Injected),
            FaultKind::Nan => nan = true,
            FaultKind::Slow | FaultKind::SlowStart => {}
        }
    }
    let mut command = stage.command(estimate, reference, applied)?;
    if nan {
        command.tau_v = [f64::NAN; 3];
        command.tau = [f64::NAN; 3];
    }
    Ok(command)
}
