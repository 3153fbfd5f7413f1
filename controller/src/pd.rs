//! PD on the ESO's estimates, the paper's first baseline (paper Section 4, Eq. 95-96).
//!
//! Sign convention: the paper prints `u = kp1 e_x + kd1 e_x' + kp2 e_phi + kd2 e_phi'` with
//! positive gains. In this model's convention that law is unstable (with the upright planar
//! model the closed loop has a pole at +46 rad/s). The stabilising law with the paper's
//! magnitudes is
//!
//! ```text
//! u = -( m (kp1 e_pos + kd1 e_pos') + kp2 e_phi + kd2 e_phi' )
//! ```
//!
//! with `m` the plane's [`mirror`] sign (`+1` xz, `-1` yz). Its upright closed-loop poles are
//! `-34.8, -2.0 +- 1.0i, -1.06` in both planes (the test `pd_law_stabilises_both_planes` checks
//! the signs against the planar model); the printed form is the same law for an input of the
//! opposite sign.

use crate::config::PdGains;
use crate::plane::{PlaneErrors, mirror};
use model::planar::Plane;

/// The PD-ESO law of both tilt planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdEso {
    gains: PdGains,
}

impl PdEso {
    /// The law with `gains` (validated by the caller).
    pub fn new(gains: &PdGains) -> Self {
        Self { gains: *gains }
    }

    /// The plane's virtual torque (Eq. 95 for xz, Eq. 96 for yz).
    pub fn plane_torque(&self, plane: Plane, e: &PlaneErrors) -> f64 {
        let g = &self.gains;
        -(mirror(plane) * (g.kp1 * e.e_pos + g.kd1 * e.de_pos)
            + g.kp2 * e.e_tilt
            + g.kd2 * e.de_tilt)
    }
}
