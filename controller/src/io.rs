//! The controller's inputs and output, plain arrays that map 1:1 onto the bus samples
//! `bus::samples::{Estimate, Reference, Command}` (without their headers).

use crate::ControlError;

/// Bits of [`Command::flags`]; the same values as `bus::samples::command_flags`.
pub mod flags {
    /// The safety filter's QP was solved and changed the nominal command.
    pub const QP_ACTIVE: u64 = 1;
    /// The QP was infeasible or the solver failed (the nominal command was passed on to the
    /// torque limit), or the relaxed QP gave up part of the barrier condition (see
    /// [`crate::qp`]).
    pub const QP_FALLBACK: u64 = 1 << 1;
    /// At least one wheel torque was clipped to the torque limit.
    pub const SATURATED: u64 = 1 << 2;
    /// The run's `[safety]` filter changed the command ([`crate::safety::TiltFilter`]).
    pub const SAFETY_FILTERED: u64 = 1 << 62;
}

/// The estimated state of one step (from the estimator).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Estimated `q = [x, y, phi_x, phi_y, phi_z]`.
    pub q: [f64; 5],
    /// Estimated `q'`.
    pub dq: [f64; 5],
    /// Estimated total disturbances `[f_x, f_phi_y, f_y, f_phi_x]` (ESO third states, Eq. 38).
    pub disturbance: [f64; 4],
}

/// The reference of one step in the model's 3D coordinates, what a law tracks. The planner's
/// planar trajectory (`planner::TrajectorySample`) becomes this in `sim::reference`; on the bus
/// it travels as `samples::Reference` (the same fields behind a header).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// Reference `q_r`.
    pub q: [f64; 5],
    /// Reference `q_r'`.
    pub dq: [f64; 5],
    /// Reference `q_r''`.
    pub ddq: [f64; 5],
    /// Feedforward virtual torques `[tau_x, tau_y, tau_z]` (Eq. 92) \[N m\].
    pub tau_ff: [f64; 3],
}

impl Reference {
    /// Rest at `q`: zero rates, accelerations and feedforward.
    pub fn rest_at(q: [f64; 5]) -> Self {
        Self { q, ..Self::default() }
    }
}

/// The command of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Commanded virtual torques `[tau_x, tau_y, tau_z]` \[N m\].
    pub tau_v: [f64; 3],
    /// The corresponding wheel torques `Omega tau_v` (Eq. 13) \[N m\].
    pub tau: [f64; 3],
    /// The law's nominal virtual torques, before the safety filter and saturation \[N m\].
    pub nominal_tau_v: [f64; 3],
    /// Barrier value `h = theta_max^2 - phi_x^2 - phi_y^2` at the estimate (Eq. 58).
    pub barrier: f64,
    /// [`flags`] bits.
    pub flags: u64,
}

/// Checks that every element of `values` is finite, naming the first that is not.
pub(crate) fn check_finite(input: &'static str, values: &[f64]) -> Result<(), ControlError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ControlError::NonFinite { input, index, value: values[index] }),
        None => Ok(()),
    }
}

impl Estimate {
    /// Fails on the first NaN or infinite element.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_finite("estimate.q", &self.q)?;
        check_finite("estimate.dq", &self.dq)?;
        check_finite("estimate.disturbance", &self.disturbance)
    }
}

impl Reference {
    /// Fails on the first NaN or infinite element.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_finite("reference.q", &self.q)?;
        check_finite("reference.dq", &self.dq)?;
        check_finite("reference.ddq", &self.ddq)?;
        check_finite("reference.tau_ff", &self.tau_ff)
    }
}
