//! LQG yaw with integral action (paper Section 3.4, Eq. 79-81).
//!
//! The plant is `phi_z'' = b tau_z` (Eq. 20, `b = gain / inertia` of
//! [`model::planar::YawModel`]); the estimate `[phi_z_hat, phi_z_hat']` comes from the
//! estimator's Kalman filter. The LQR gain `K` minimises Eq. 79 with the configured `Q`, `R`
//! (paper: `diag(0.7, 0.7)`, `0.01`). The integral `w = k_i int (phi_z - phi_zr) dt` (Eq. 81) is
//! read as the shift of the LQR's reference, as the paper's text says ("the reference for the
//! LQG controller"):
//!
//! ```text
//! tau_z = -K1 (e + w) - K2 e' + phi_zr'' / b,     w' = k_i e,     e = phi_z_hat - phi_zr
//! ```
//!
//! With the paper's numbers (`K = [-8.37, -8.39]`, `b = -38.9`, `k_i = 30`) the continuous
//! closed loop has poles `-325.4` and `-0.45 +- 5.46i`: a lightly damped yaw mode that decays
//! by `e^{-0.45 t}`. The integral is advanced by forward Euler once per period.

use crate::ControlError;
use crate::config::YawGains;
use crate::io::{Estimate, Reference};
use crate::sampled::{spectral_radius, zoh};
use model::Params;
use model::planar::YawModel;
use model::riccati::lqr;
use nalgebra::{DMatrix, Matrix3};

/// The yaw law and its integral state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqgYaw {
    k: [f64; 2],
    k_i: f64,
    b: f64,
    period: f64,
    integral: f64,
}

impl LqgYaw {
    /// Designs the LQR for the robot `params` with `gains`, checks that the loop with the
    /// integral is stable when sampled at `period`, and starts with `w = 0`.
    pub fn new(params: &Params, gains: &YawGains, period: f64) -> Result<Self, ControlError> {
        let yaw = YawModel::new(params);
        let b = yaw.gain / yaw.inertia;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let bm = DMatrix::from_row_slice(2, 1, &[0.0, b]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&gains.q));
        let r = DMatrix::from_element(1, 1, gains.r);
        let k = lqr(&a, &bm, &q, &r)?;
        let k = [k[(0, 0)], k[(0, 1)]];
        let (ad, bd) = zoh(&a, &bm, period);
        // Sampled loop over [e, e', w]: tau = -K1 (e + w) - K2 e', w_{k+1} = w_k + T k_i e_k.
        let closed = Matrix3::new(
            ad[(0, 0)] - bd[0] * k[0],
            ad[(0, 1)] - bd[0] * k[1],
            -bd[0] * k[0],
            ad[(1, 0)] - bd[1] * k[0],
            ad[(1, 1)] - bd[1] * k[1],
            -bd[1] * k[0],
            period * gains.k_i,
            0.0,
            1.0,
        );
        let radius = spectral_radius(&DMatrix::from_column_slice(3, 3, closed.as_slice()));
        if radius.is_nan() || radius >= 1.0 {
            return Err(ControlError::PeriodTooLong { law: "LQG yaw", period, radius });
        }
        Ok(Self { k, k_i: gains.k_i, b, period, integral: 0.0 })
    }

    /// The LQR gain `[K1, K2]` (`tau_z = -K x`).
    pub fn gain(&self) -> [f64; 2] {
        self.k
    }

    /// The input gain `b` of `phi_z'' = b tau_z` (Eq. 20) \[1/(kg m^2)\].
    pub fn input_gain(&self) -> f64 {
        self.b
    }

    /// The integral state `w` \[rad\].
    pub fn integral(&self) -> f64 {
        self.integral
    }

    fn law(&self, est: &Estimate, reference: &Reference) -> (f64, f64) {
        let e = est.q[4] - reference.q[4];
        let de = est.dq[4] - reference.dq[4];
        let tau = -self.k[0] * (e + self.integral) - self.k[1] * de + reference.ddq[4] / self.b;
        (tau, e)
    }

    /// This step's `tau_z`; then advances the integral over the period.
    pub fn torque(&mut self, est: &Estimate, reference: &Reference) -> f64 {
        let (tau, e) = self.law(est, reference);
        self.integral += self.period * self.k_i * e;
        tau
    }

    /// Bumpless start: sets `w` so that this estimate and reference give exactly
    /// `applied_tau_z` (the torque the plant is holding), so a swap to this law does not jump.
    pub fn reset(&mut self, est: &Estimate, reference: &Reference, applied_tau_z: f64) {
        self.integral = 0.0;
        let (tau_at_zero, _) = self.law(est, reference);
        self.integral = (tau_at_zero - applied_tau_z) / self.k[0];
    }
}
