//! Virtual to wheel torques `tau = Omega tau_v` (Eq. 13) and the wheel torque limit.

use model::Params;
use model::omega::{omega, omega_inverse};
use nalgebra::{Matrix3, Vector3};

/// The torque map of one robot with its limit `|tau_i| <= tau_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueMap {
    omega: Matrix3<f64>,
    omega_inv: Matrix3<f64>,
    tau_max: f64,
}

/// A command after saturation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saturated {
    /// Virtual torques `Omega^-1 tau`.
    pub tau_v: [f64; 3],
    /// Wheel torques, each within `[-tau_max, tau_max]`.
    pub tau: [f64; 3],
    /// Whether a wheel torque was clipped (by more than `1e-9 tau_max`, so that a QP answer
    /// on the limit up to solver tolerance does not count).
    pub clipped: bool,
}

impl TorqueMap {
    /// The map of the robot `params` with limit `tau_max` (> 0, validated by the caller).
    pub fn new(params: &Params, tau_max: f64) -> Self {
        Self { omega: omega(params), omega_inv: omega_inverse(params), tau_max }
    }

    /// `Omega` (Eq. 13).
    pub fn omega(&self) -> &Matrix3<f64> {
        &self.omega
    }

    /// The wheel torque limit \[N m\].
    pub fn tau_max(&self) -> f64 {
        self.tau_max
    }

    /// Wheel torques `Omega tau_v`.
    pub fn wheel(&self, tau_v: &[f64; 3]) -> Vector3<f64> {
        self.omega * Vector3::from(*tau_v)
    }

    /// Whether `Omega tau_v` is within the limit.
    pub fn within_limits(&self, tau_v: &[f64; 3]) -> bool {
        self.wheel(tau_v).iter().all(|t| t.abs() <= self.tau_max)
    }

    /// Clips each wheel torque to `[-tau_max, tau_max]` and maps back to virtual torques; a
    /// command within the limit is returned as it is (bit for bit).
    pub fn saturate(&self, tau_v: &[f64; 3]) -> Saturated {
        let wheel = self.wheel(tau_v);
        if wheel.iter().all(|t| t.abs() <= self.tau_max) {
            return Saturated { tau_v: *tau_v, tau: wheel.into(), clipped: false };
        }
        let clipped_wheel = wheel.map(|t| t.clamp(-self.tau_max, self.tau_max));
        let clipped = (wheel - clipped_wheel).amax() > 1e-9 * self.tau_max;
        let v = self.omega_inv * clipped_wheel;
        Saturated { tau_v: v.into(), tau: clipped_wheel.into(), clipped }
    }
}
