//! LQR on the 3D model linearised at upright rest, the paper's second baseline (paper Section 4,
//! Eq. 97-98).
//!
//! `K` is computed from the model, `(A, B) = model::linear::linearize_upright` (state `[q, q']`,
//! input the real wheel torques) and `model::riccati::lqr` with the configured `Q`, `R`
//! (paper: `Q = diag(5, 5, 9, 9, 3, 5, 5, 9, 9, 3)`, `R = diag(3, 3, 3)`). The law is
//! `tau = -K ([q_hat, q_hat'] - [q_r, q_r'])` on the estimated state, returned as virtual
//! torques `Omega^-1 tau` like every other law.

use crate::ControlError;
use crate::config::LqrWeights;
use crate::io::{Estimate, Reference};
use crate::sampled::{spectral_radius, zoh};
use model::Params;
use model::linear::linearize_upright;
use model::omega::omega_inverse;
use model::riccati::lqr;
use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};

/// The LQR-3D law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lqr3d {
    gain: SMatrix<f64, 3, 10>,
    omega_inv: Matrix3<f64>,
}

impl Lqr3d {
    /// Designs the gain for the robot `params` with `weights` and checks that it stabilises
    /// the linear model sampled at `period`.
    pub fn new(params: &Params, weights: &LqrWeights, period: f64) -> Result<Self, ControlError> {
        let (a, b) = linearize_upright(params);
        let a = DMatrix::from_column_slice(10, 10, a.as_slice());
        let b = DMatrix::from_column_slice(10, 3, b.as_slice());
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&weights.q));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&weights.r));
        let k = lqr(&a, &b, &q, &r)?;
        let (ad, bd) = zoh(&a, &b, period);
        let radius = spectral_radius(&(ad - bd * &k));
        if radius.is_nan() || radius >= 1.0 {
            return Err(ControlError::PeriodTooLong { law: "LQR-3D", period, radius });
        }
        Ok(Self {
            gain: SMatrix::from_column_slice(k.as_slice()),
            omega_inv: omega_inverse(params),
        })
    }

    /// The gain `K` (3 x 10, `tau = -K x`), to compare with the paper's Eq. 98.
    pub fn gain(&self) -> &SMatrix<f64, 3, 10> {
        &self.gain
    }

    /// Wheel torques `-K (x_hat - x_r)`.
    pub fn wheel_torques(&self, est: &Estimate, reference: &Reference) -> Vector3<f64> {
        let mut e = SVector::<f64, 10>::zeros();
        for i in 0..5 {
            e[i] = est.q[i] - reference.q[i];
            e[i + 5] = est.dq[i] - reference.dq[i];
        }
        -(self.gain * e)
    }

    /// The same command as virtual torques `Omega^-1 tau`.
    pub fn virtual_torques(&self, est: &Estimate, reference: &Reference) -> Vector3<f64> {
        self.omega_inv * self.wheel_torques(est, reference)
    }
}
