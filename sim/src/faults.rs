//! Faults injected into a run's built-in controller at given steps (the scenario's
//! `[[faults]]`), applied the same way by both runners, so that what the lockstep does with a
//! failing controller can be tested, in process as across processes:
//!
//! ```toml
//! [[faults]]
//! step = 300
//! kind = "error"   # the controller's step returns an error (its process fails)
//! [[faults]]
//! step = 400
//! kind = "slow"    # the step takes `ms` longer (past the step deadline, a deadline miss)
//! ms = 150.0
//! [[faults]]
//! step = 500
//! kind = "nan"     # the command's torques are NaN (refused by the gate)
//! ```
//!
//! A fault applies to whichever built-in controller instance computes that step; an external
//! controller (`exec`) is the user's to make fail.

use crate::stages::{ControllerStage, StageError};
use bus::samples::{Command, Estimate, Reference};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// What goes wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The step returns an error ([`StageError::Injected`]).
    Error,
    /// The step takes [`InjectedFault::ms`] longer.
    Slow,
    /// The command's `tau_v` and `tau` are NaN.
    Nan,
}

/// One injected fault.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InjectedFault {
    /// The step whose controller step goes wrong.
    pub step: u64,
    /// How.
    pub kind: FaultKind,
    /// `slow` only: how much longer the step takes \[ms\].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ms: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl InjectedFault {
    /// Checks the fault (`faults[i]` in messages).
    pub fn validate(&self, i: usize) -> Result<(), String> {
        match self.kind {
            FaultKind::Slow if !(self.ms.is_finite() && self.ms > 0.0) => {
                Err(format!("faults[{i}]: a slow fault needs ms > 0, not {}", self.ms))
            }
            FaultKind::Error | FaultKind::Nan if self.ms != 0.0 => {
                Err(format!("faults[{i}]: ms is for kind = \"slow\" only"))
            }
            _ => Ok(()),
        }
    }
}

/// The controller's step at `step` with the faults of `faults` applied: slowed down before
/// it computes, failed instead of computing, or with NaN torques in its command.
pub fn controller_step(
    stage: &mut ControllerStage,
    faults: &[InjectedFault],
    step: u64,
    estimate: &Estimate,
    reference: &Reference,
) -> Result<Command, StageError> {
    let mut nan = false;
    for fault in faults.iter().filter(|f| f.step == step) {
        match fault.kind {
            FaultKind::Error => return Err(StageError::Injected),
            FaultKind::Slow => std::thread::sleep(Duration::from_secs_f64(fault.ms / 1e3)),
            FaultKind::Nan => nan = true,
        }
    }
    let mut command = stage.on_inputs(estimate, reference)?;
    if nan {
        command.tau_v = [f64::NAN; 3];
        command.tau = [f64::NAN; 3];
    }
    Ok(command)
}
