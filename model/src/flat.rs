//! Differential flatness of the tilt planes (paper Section 3.5, Eq. 82-93).
//!
//! Eliminating the torque from the xz plane (`r_b` times row 1 plus row 2 of Eq. 17) and taking
//! small angles gives `S1 x'' + S2 phi'' = g l m_a phi` (Eq. 84). The flat output
//! `F = S1 x + S2 phi` (Eq. 87) gives `phi = F'' / (g l m_a)` (Eq. 91) and
//! `x = (F - S2 F'' / (g l m_a)) / S1` (Eq. 90).
//!
//! The yz plane written in `(y, psi = -phi_x)` with input `-tau_x` is exactly the xz plane with
//! `J_ax` in place of `J_ay`, so the same maps hold there with the plane's own `S2`; the flat tilt
//! is `psi` and [`FlatMaps::tilt_sign`] turns it back into `phi_x`.

use crate::Params;
use crate::planar::{PlanarModel, Plane};

/// The constants of the flat maps of one tilt plane of one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatMaps {
    /// The plane these maps belong to.
    pub plane: Plane,
    /// `S1 = m14(0) + r_b m11` (Eq. 84).
    pub s1: f64,
    /// `S2 = m44 + r_b m14(0)` (Eq. 84; `m33` in place of `m44` for yz).
    pub s2: f64,
    /// `g l m_a`.
    pub mgl: f64,
    params: Params,
}

/// Position, tilt and their derivatives up to second order, plus the feedforward virtual torque,
/// recovered from the flat output of one plane.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FlatState {
    /// Position \[m\].
    pub pos: f64,
    /// Velocity \[m/s\].
    pub vel: f64,
    /// Acceleration \[m/s^2\].
    pub acc: f64,
    /// Tilt in the model's convention \[rad\] (`phi_y` for xz, `phi_x` for yz).
    pub phi: f64,
    /// Tilt rate \[rad/s\].
    pub dphi: f64,
    /// Tilt acceleration \[rad/s^2\].
    pub ddphi: f64,
    /// Feedforward virtual torque of the plane (`tau_y` for xz, `tau_x` for yz) \[N m\] (Eq. 92).
    pub torque: f64,
}

impl FlatMaps {
    /// The flat maps of one plane of a robot.
    pub fn new(p: &Params, plane: Plane) -> Self {
        let model = PlanarModel::at(p, plane, 0.0, 0.0);
        let sign = Self::tilt_sign(plane);
        // In flat coordinates (pos, sign * phi) the coupling term is m14 for both planes.
        let (m11, m14, m44) = (model.m[(0, 0)], sign * model.m[(0, 1)], model.m[(1, 1)]);
        Self {
            plane,
            s1: m14 + p.r_b * m11,
            s2: m44 + p.r_b * m14,
            mgl: p.g * p.l * p.m_a,
            params: *p,
        }
    }

    /// Sign from the flat tilt to the model's angle: `+1` for xz (`phi_y`), `-1` for yz (`phi_x`,
    /// whose positive direction leans the top towards -y).
    pub fn tilt_sign(plane: Plane) -> f64 {
        match plane {
            Plane::Xz => 1.0,
            Plane::Yz => -1.0,
        }
    }

    /// Flat tilt from the flat output's second derivative (Eq. 91).
    pub fn flat_tilt(&self, f2: f64) -> f64 {
        f2 / self.mgl
    }

    /// Position from the flat output and its second derivative (Eq. 90).
    pub fn position(&self, f0: f64, f2: f64) -> f64 {
        (f0 - self.s2 * f2 / self.mgl) / self.s1
    }

    /// Flat output from position and the model's tilt angle (Eq. 87).
    pub fn flat_output(&self, pos: f64, phi: f64) -> f64 {
        self.s1 * pos + self.s2 * Self::tilt_sign(self.plane) * phi
    }

    /// Everything of the plane from `[F, F', F'', F''', F'''']` (Eq. 90-92).
    ///
    /// The torque comes from the plane's exact second row `m(phi)_21 pos'' + m_22 phi'' + N_2 =
    /// J_2 u`, so the feedforward agrees with the nonlinear plane along the reference.
    pub fn state(&self, f: [f64; 5]) -> FlatState {
        let [f0, f1, f2, f3, f4] = f;
        let sign = Self::tilt_sign(self.plane);
        let phi = sign * self.flat_tilt(f2);
        let dphi = sign * self.flat_tilt(f3);
        let ddphi = sign * self.flat_tilt(f4);
        let acc = self.position(f2, f4);
        let model = PlanarModel::at(&self.params, self.plane, phi, dphi);
        let torque = (model.m[(1, 0)] * acc + model.m[(1, 1)] * ddphi + model.n[1]) / model.j[1];
        FlatState {
            pos: self.position(f0, f2),
            vel: self.position(f1, f3),
            acc,
            phi,
            dphi,
            ddphi,
            torque,
        }
    }
}
