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
    /// The run's `[safety]` filter relaxed the obstacle barrier: no torque met every obstacle
    /// row with the tilt rows and the torque limit ([`crate::ecbf::obstacle`]).
    pub const OBSTACLE_RELAXED: u64 = 1 << 61;
}

/// How many obstacle half-planes a [`Reference`] carries at most (`samples::OBSTACLE_ROWS`).
pub const OBSTACLE_ROWS: usize = 4;

/// One obstacle as the half-plane `n . p_F <= d` the flat output `p_F` must keep
/// ([`crate::ecbf::obstacle`]): the obstacle's supporting line moved out by the footprint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HalfPlane {
    /// Outward unit normal `n = [n_x, n_y]` (from the robot towards the obstacle).
    pub normal: [f64; 2],
    /// Offset `d` \[m\].
    pub offset: f64,
    /// Rate `d'` of the offset \[m/s\] (0 for a static obstacle).
    pub speed: f64,
}

impl HalfPlane {
    /// The half-planes of a bus reference's flat fields (`samples::Reference::obstacle_*`),
    /// with how many are set (a count beyond [`OBSTACLE_ROWS`] is kept for
    /// [`Reference::validate`] to refuse).
    pub fn rows_of(
        count: u64,
        normal: &[f64; 2 * OBSTACLE_ROWS],
        offset: &[f64; OBSTACLE_ROWS],
        speed: &[f64; OBSTACLE_ROWS],
    ) -> ([HalfPlane; OBSTACLE_ROWS], usize) {
        let rows = std::array::from_fn(|i| HalfPlane {
            normal: [normal[2 * i], normal[2 * i + 1]],
            offset: offset[i],
            speed: speed[i],
        });
        (rows, usize::try_from(count).unwrap_or(usize::MAX))
    }

    /// `h = d - n . p`: how far the point `p` is inside the half-plane \[m\].
    pub fn margin(&self, p: [f64; 2]) -> f64 {
        self.offset - self.normal[0] * p[0] - self.normal[1] * p[1]
    }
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
    /// The nearest obstacles' half-planes, nearest first (the first [`Reference::obstacle_count`]
    /// are set).
    pub obstacles: [HalfPlane; OBSTACLE_ROWS],
    /// How many of [`Reference::obstacles`] are set.
    pub obstacle_count: usize,
}

impl Reference {
    /// The obstacle half-planes that are set.
    pub fn obstacles(&self) -> &[HalfPlane] {
        &self.obstacles[..self.obstacle_count.min(OBSTACLE_ROWS)]
    }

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
        check_finite("reference.tau_ff", &self.tau_ff)?;
        if self.obstacle_count > OBSTACLE_ROWS {
            return Err(ControlError::TooManyObstacles(self.obstacle_count));
        }
        for (index, o) in self.obstacles().iter().enumerate() {
            let values = [o.normal[0], o.normal[1], o.offset, o.speed];
            if let Some(&value) = values.iter().find(|v| !v.is_finite()) {
                return Err(ControlError::NonFinite { input: "reference.obstacles", index, value });
            }
        }
        Ok(())
    }
}
