//! One tilt plane's view of the estimate and the reference.
//!
//! Conventions (model crate): the xz plane is `(x, phi_y)` driven by `tau_y`, the yz plane
//! `(y, phi_x)` driven by `tau_x`; `phi_y > 0` leans the top towards +x, `phi_x > 0` towards -y.
//! So the yz plane is the xz plane with the position mirrored, `y -> -y` (check with the planar
//! model: xz has `x'' = -21.2 phi - 13.3 u`, `phi'' = 52.6 phi + 24.4 u`, yz has
//! `y'' = +21.2 phi + 13.3 u` and the same tilt row): every law uses one design for both planes
//! and multiplies its position terms by [`mirror`].

use crate::io::{Estimate, Reference};
use model::Params;
use model::planar::{PlanarModel, Plane};
use nalgebra::Vector2;

/// `+1` for xz, `-1` for yz: the sign that maps the plane's position onto the xz design.
pub fn mirror(plane: Plane) -> f64 {
    match plane {
        Plane::Xz => 1.0,
        Plane::Yz => -1.0,
    }
}

/// Where a plane's quantities sit in the 5-vectors `q`, the disturbance 4-vector and `tau_v`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlaneIndex {
    /// Index of the position in `q` (0 = x, 1 = y).
    pub pos: usize,
    /// Index of the tilt in `q` (3 = phi_y, 2 = phi_x).
    pub tilt: usize,
    /// Index of the plane's first total disturbance `f_pos` (then `f_tilt`).
    pub f: usize,
    /// Index of the plane's virtual torque in `tau_v` (1 = tau_y, 0 = tau_x).
    pub torque: usize,
}

impl PlaneIndex {
    /// The indices of `plane`.
    pub fn of(plane: Plane) -> Self {
        match plane {
            Plane::Xz => Self { pos: 0, tilt: 3, f: 0, torque: 1 },
            Plane::Yz => Self { pos: 1, tilt: 2, f: 2, torque: 0 },
        }
    }
}

/// Both planes, in the order the laws iterate them.
pub const PLANES: [Plane; 2] = [Plane::Xz, Plane::Yz];

/// Tracking errors of one plane (estimate minus reference) with the reference's accelerations,
/// and the ESO's total disturbance and input gain at the estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneErrors {
    /// `e1 = pos_hat - pos_r` (Eq. 39).
    pub e_pos: f64,
    /// `e2 = phi_hat - phi_r` (Eq. 39).
    pub e_tilt: f64,
    /// `e1' = pos_hat' - pos_r'`.
    pub de_pos: f64,
    /// `e2' = phi_hat' - phi_r'`.
    pub de_tilt: f64,
    /// `pos_r''`.
    pub acc_r: f64,
    /// `phi_r''`.
    pub ddtilt_r: f64,
    /// Estimated total disturbance `[f_pos, f_tilt]` (Eq. 38).
    pub f: Vector2<f64>,
    /// Input gain `g = M^-1 J` at the estimated tilt (Eq. 22).
    pub g: Vector2<f64>,
}

impl PlaneErrors {
    /// The errors of `plane` for this estimate and reference.
    pub fn new(params: &Params, plane: Plane, est: &Estimate, reference: &Reference) -> Self {
        let i = PlaneIndex::of(plane);
        let (phi, dphi) = (est.q[i.tilt], est.dq[i.tilt]);
        Self {
            e_pos: est.q[i.pos] - reference.q[i.pos],
            e_tilt: phi - reference.q[i.tilt],
            de_pos: est.dq[i.pos] - reference.dq[i.pos],
            de_tilt: dphi - reference.dq[i.tilt],
            acc_r: reference.ddq[i.pos],
            ddtilt_r: reference.ddq[i.tilt],
            f: Vector2::new(est.disturbance[i.f], est.disturbance[i.f + 1]),
            g: PlanarModel::at(params, plane, phi, dphi).input_gain(),
        }
    }
}
