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

    /// The half-plane separating the point `p` from the disc `disc`: normal
    /// `n = (c - p) / |c - p|`, offset `n . c - radius`, rate `n . v` (the normal held over the
    /// step); `None` at the disc's centre, where no normal is defined.
    pub fn separating(disc: &Disc, p: [f64; 2]) -> Option<Self> {
        let to = [disc.centre[0] - p[0], disc.centre[1] - p[1]];
        let d = to[0].hypot(to[1]);
        (d > 0.0).then(|| {
            let normal = [to[0] / d, to[1] / d];
            let dot = |v: [f64; 2]| normal[0] * v[0] + normal[1] * v[1];
            HalfPlane { normal, offset: dot(disc.centre) - disc.radius, speed: dot(disc.velocity) }
        })
    }
}

/// A moving obstacle's disc, its radius grown by the footprint: the flat output must keep out
/// of it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Disc {
    /// Centre \[m\].
    pub centre: [f64; 2],
    /// Radius with the footprint added \[m\].
    pub radius: f64,
    /// Velocity of the centre \[m/s\].
    pub velocity: [f64; 2],
}

impl Disc {
    /// The discs of a bus reference's `obstacle_disc` field (`[c_x, c_y, radius, v_x, v_y]` per
    /// row; radius 0: a static obstacle's row, `None`).
    pub fn rows_of(values: &[f64; 5 * OBSTACLE_ROWS]) -> [Option<Disc>; OBSTACLE_ROWS] {
        std::array::from_fn(|i| {
            let v = &values[5 * i..5 * i + 5];
            (v[2] != 0.0).then(|| Disc {
                centre: [v[0], v[1]],
                radius: v[2],
                velocity: [v[3], v[4]],
            })
        })
    }

    /// The `obstacle_disc` values of `rows` (see [`Disc::rows_of`]).
    pub fn values_of(rows: &[Option<Disc>; OBSTACLE_ROWS]) -> [f64; 5 * OBSTACLE_ROWS] {
        let mut values = [0.0; 5 * OBSTACLE_ROWS];
        for (v, disc) in values.chunks_mut(5).zip(rows) {
            if let Some(d) = disc {
                v.copy_from_slice(&[
                    d.centre[0],
                    d.centre[1],
                    d.radius,
                    d.velocity[0],
                    d.velocity[1],
                ]);
            }
        }
        values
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
    /// Per row of [`Reference::obstacles`], the mover's disc it was taken from (`None` for a
    /// static obstacle): [`Reference::obstacles_at`] takes the half-plane again at the robot.
    pub discs: [Option<Disc>; OBSTACLE_ROWS],
}

impl Reference {
    /// The obstacle half-planes that are set.
    pub fn obstacles(&self) -> &[HalfPlane] {
        &self.obstacles[..self.obstacle_count.min(OBSTACLE_ROWS)]
    }

    /// The half-planes that are set, a mover's taken again as the one separating the flat
    /// output `p_f` of the robot (not of the reference, which may run through a mover) from its
    /// disc.
    pub fn obstacles_at(&self, p_f: [f64; 2]) -> ([HalfPlane; OBSTACLE_ROWS], usize) {
        let mut rows = self.obstacles;
        for (row, disc) in rows.iter_mut().zip(&self.discs) {
            if let Some(moved) = disc.as_ref().and_then(|d| HalfPlane::separating(d, p_f)) {
                *row = moved;
            }
        }
        (rows, self.obstacles().len())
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
            let disc = self.discs[index].unwrap_or_default();
            let values = [o.normal[0], o.normal[1], o.offset, o.speed];
            let mut values =
                values.into_iter().chain(disc.centre).chain([disc.radius]).chain(disc.velocity);
            if let Some(value) = values.find(|v| !v.is_finite()) {
                return Err(ControlError::NonFinite { input: "reference.obstacles", index, value });
            }
        }
        Ok(())
    }
}
