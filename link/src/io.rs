//! What a controller receives every step ([`Input`]) and what it answers ([`Output`]).
//!
//! Frames and units (the model's conventions, see `docs/architecture.md`): world axes x, y on
//! the floor and z up; `q = [x, y, phi_x, phi_y, phi_z]` with the ball's position `x, y` \[m\],
//! the body's tilts `phi_x` (about x, > 0 leans the top towards -y) and `phi_y` (about y, > 0
//! leans it towards +x) and its yaw `phi_z` \[rad\]; rates in \[m/s\] and \[rad/s\]. Virtual
//! torques `tau_v = [tau_x, tau_y, tau_z]` \[N m\] act about the world axes; the wheel torques
//! are `tau = Omega tau_v` (Eq. 13).

use model::Params;
use samples::{Admission, Estimate, Reference};

/// What every step of a run shares, from the supervisor's [`Admission`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Control period: one lockstep step \[s\].
    pub period: f64,
    /// Tilt bound `theta_max` of the cone `phi_x^2 + phi_y^2 <= theta_max^2` (Eq. 58) \[rad\].
    pub theta_max: f64,
    /// Wheel torque limit `|tau_i| <= tau_max` \[N m\]: a command over it is refused.
    pub tau_max: f64,
    /// `Omega` (Eq. 13), row-major: `tau = Omega tau_v`.
    pub omega: [f64; 9],
    /// The run's robot: Table 1 with the scenario's `[params]`, for designing gains on the
    /// robot that is actually controlled.
    pub params: Params,
}

impl Limits {
    /// The limits an admission carries.
    pub fn of(admission: &Admission) -> Self {
        Self {
            period: admission.control_period,
            theta_max: admission.theta_max,
            tau_max: admission.tau_max,
            omega: admission.omega,
            params: Params::from_array(admission.params),
        }
    }

    /// Wheel torques `Omega tau_v` (Eq. 13) \[N m\].
    pub fn wheel_torques(&self, tau_v: &[f64; 3]) -> [f64; 3] {
        let o = &self.omega;
        std::array::from_fn(|i| {
            o[3 * i] * tau_v[0] + o[3 * i + 1] * tau_v[1] + o[3 * i + 2] * tau_v[2]
        })
    }

    /// The barrier `h = theta_max^2 - phi_x^2 - phi_y^2` (Eq. 58) at the tilts of `q`.
    pub fn barrier(&self, q: &[f64; 5]) -> f64 {
        self.theta_max * self.theta_max - q[2] * q[2] - q[3] * q[3]
    }
}

/// What a controller receives at step `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input {
    /// The lockstep step `k`.
    pub step: u64,
    /// Simulated time `t_k = k T` \[s\].
    pub time: f64,
    /// The estimator's output of step `k`: `q` (`q_hat`), `dq` (`q_hat'`) and `disturbance`,
    /// the ESO's total disturbances `[f_x, f_phi_y, f_y, f_phi_x]` (Eq. 38) \[m/s^2, rad/s^2\].
    pub estimate: Estimate,
    /// The planner's reference of step `k`: `q` (`q_r`), `dq`, `ddq` and the feedforward
    /// virtual torques `tau_ff` of the flat trajectory (Eq. 92) \[N m\].
    pub reference: Reference,
    /// The virtual torques the plant applied over `[t_{k-1}, t_k]` \[N m\] (zero at `k = 0`).
    pub applied_tau_v: [f64; 3],
    /// Period and limits of the run.
    pub limits: Limits,
    /// This is the first step this instance commands, and it replaces another controller
    /// (a swap or a restart): start internal states from this step's estimate, reference and
    /// applied torque, so that the take-over does not jump.
    pub taking_over: bool,
}

/// What a controller answers at step `k`. Only `tau_v` is required; the rest are diagnostics
/// that go into the log (and are derived when absent).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output {
    /// Commanded virtual torques `[tau_x, tau_y, tau_z]` \[N m\].
    pub tau_v: [f64; 3],
    /// Wheel torques; `Omega tau_v` when absent \[N m\].
    pub tau: Option<[f64; 3]>,
    /// The law's torques before any safety filter; `tau_v` when absent \[N m\].
    pub nominal_tau_v: Option<[f64; 3]>,
    /// Barrier value `h` (Eq. 58); at the estimate when absent.
    pub barrier: Option<f64>,
    /// The controller's own flags (`bus::samples::command_flags`: `QP_ACTIVE`, `QP_FALLBACK`,
    /// `SATURATED`, or any bit of the user's below bit 63, which is reserved).
    pub flags: u64,
}

impl Output {
    /// An answer of virtual torques only.
    pub fn torques(tau_v: [f64; 3]) -> Self {
        Self { tau_v, ..Self::default() }
    }
}
