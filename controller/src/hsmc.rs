//! Hierarchical sliding mode control on the ESO's estimates (paper Section 3.2, Eq. 39-50).
//!
//! Per plane, with the errors of [`PlaneErrors`] and the ESO's `f_hat`:
//! `s = k_alpha (e1' + k1 e1) + k_beta (e2' + k2 e2)` (Eq. 40-43) and
//!
//! ```text
//! (k_alpha g1 + k_beta g2) u_r = k_alpha (x_r'' - f1 - k1 e1') + k_beta (phi_r'' - f2 - k2 e2')
//! (k_alpha g1 + k_beta g2) u_s = -k s - eta sat(s / boundary)
//! u = u_r + u_s                                                              (Eq. 48-50)
//! ```
//!
//! Differences from the paper's text, and why:
//! - the reference's accelerations `x_r''`, `phi_r''` are fed forward in `u_r` (the paper's
//!   Eq. 47 drops them; with them, `s' = -k s - eta sat(s)` holds along any reference);
//! - the rates are the ESO's `q2_hat` (Eq. 37), not `q2_hat + gamma1/eps (y - q1_hat)` of
//!   Eq. 40-41: the innovation term multiplies measurement noise by `gamma1/eps = 300`;
//! - `sign(s)` is replaced by a boundary-layer saturation so the command stays smooth;
//! - in the yz plane `k_alpha` enters with the plane's [`mirror`] sign (see [`crate::plane`]).

use crate::ControlError;
use crate::config::HsmcGains;
use crate::plane::{PlaneErrors, mirror};
use model::Params;
use model::planar::{PlanarModel, Plane};

/// The HSMC of both tilt planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hsmc {
    gains: HsmcGains,
}

/// `(c, r)` of the xz plane at upright, `x'' = c phi + r phi''` once the torque is eliminated
/// from the linearised planar model (`x'' = a1 phi + g1 u`, `phi'' = a2 phi + g2 u`,
/// `r = g1 / g2`, `c = a1 - r a2`). These set the sliding dynamics (see [`HsmcGains`]).
pub fn sliding_coefficients(params: &Params) -> (f64, f64) {
    let model = PlanarModel::at(params, Plane::Xz, 0.0, 0.0);
    let (m11, m12, m22) = (model.m[(0, 0)], model.m[(0, 1)], model.m[(1, 1)]);
    let det = m11 * m22 - m12 * m12;
    let (j1, j2) = (model.j[0], model.j[1]);
    // M^-1 J and M^-1 [0, m_a g l] by the adjugate; det > 0 for valid parameters.
    let r = (m22 * j1 - m12 * j2) / (m11 * j2 - m12 * j1);
    let mgl = params.m_a * params.g * params.l;
    (mgl * (-m12 - r * m11) / det, r)
}

/// `sat(s / boundary)`, `sign(s)` for a zero boundary (and 0 at `s = 0`).
fn saturation(s: f64, boundary: f64) -> f64 {
    if boundary > 0.0 {
        (s / boundary).clamp(-1.0, 1.0)
    } else if s == 0.0 {
        0.0
    } else {
        s.signum()
    }
}

impl Hsmc {
    /// The law for the robot `params` with `gains`, refused if its sliding dynamics are not
    /// stable (see [`HsmcGains::validate`]).
    pub fn new(params: &Params, gains: &HsmcGains) -> Result<Self, ControlError> {
        let (c, r) = sliding_coefficients(params);
        gains.validate(c, r)?;
        Ok(Self { gains: *gains })
    }

    /// The total sliding surface `s` of Eq. 42 for a plane.
    pub fn surface(&self, plane: Plane, e: &PlaneErrors) -> f64 {
        let g = &self.gains;
        mirror(plane) * g.k_alpha * (e.de_pos + g.k1 * e.e_pos)
            + g.k_beta * (e.de_tilt + g.k2 * e.e_tilt)
    }

    /// The plane's virtual torque `u = u_r + u_s` (Eq. 48-50).
    pub fn plane_torque(&self, plane: Plane, e: &PlaneErrors) -> Result<f64, ControlError> {
        let g = &self.gains;
        let ka = mirror(plane) * g.k_alpha;
        let kb = g.k_beta;
        let den = ka * e.g[0] + kb * e.g[1];
        if den.is_nan() || den.abs() <= 1e-6 * (ka * e.g[0]).abs().max((kb * e.g[1]).abs()) {
            return Err(ControlError::SingularInputGain(den));
        }
        let s = self.surface(plane, e);
        let reach = ka * (e.acc_r - e.f[0] - g.k1 * e.de_pos)
            + kb * (e.ddtilt_r - e.f[1] - g.k2 * e.de_tilt);
        let switch = -g.k * s - g.eta * saturation(s, g.boundary);
        Ok((reach + switch) / den)
    }
}
