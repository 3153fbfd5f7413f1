//! The planar models of paper Section 2.3 (Eq. 17-20): xz, yz and yaw.
//!
//! Each plane reads `M [pos'', phi''] + N + d = J u` with `u` the plane's virtual torque
//! (`tau_y` for xz, `tau_x` for yz). The coefficients follow the conventions of [`crate::eom`]:
//! `phi_y > 0` leans the top towards +x, `phi_x > 0` towards -y.

use crate::Params;
use nalgebra::{Matrix2, Vector2};

/// Which of the two tilt planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Plane {
    /// Position x and pitch phi_y, driven by tau_y (Eq. 17).
    Xz,
    /// Position y and roll phi_x, driven by tau_x (Eq. 19).
    Yz,
}

/// The coefficients of one tilt plane at one state: `M q'' + N = J u` (Eq. 17 / Eq. 19).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarModel {
    /// Inertia matrix `M` over `[position, tilt]`.
    pub m: Matrix2<f64>,
    /// Coriolis and gravity vector `N`.
    pub n: Vector2<f64>,
    /// Input vector `J` (generalised forces per unit virtual torque).
    pub j: Vector2<f64>,
}

/// Constant pieces shared by both planes.
fn wheel_terms(p: &Params) -> (f64, f64, f64) {
    let w = 3.0 * p.j_w / (4.0 * p.r_w * p.r_w);
    let m11 = p.j_b / (p.r_b * p.r_b) + w + p.m_a + p.m_b;
    (w, m11, p.m_a * p.l * p.l + w * p.r_b * p.r_b)
}

impl PlanarModel {
    /// The plane's model at tilt `phi` and tilt rate `dphi` (the position does not enter).
    pub fn at(p: &Params, plane: Plane, phi: f64, dphi: f64) -> Self {
        let (w, m11, m_tilt) = wheel_terms(p);
        let (s, c) = phi.sin_cos();
        let mgl = p.g * p.l * p.m_a;
        match plane {
            Plane::Xz => {
                let m14 = p.l * p.m_a * c - w * p.r_b;
                Self {
                    m: Matrix2::new(m11, m14, m14, m_tilt + p.j_ay),
                    n: Vector2::new(-dphi * dphi * p.l * p.m_a * s, -mgl * s),
                    j: Vector2::new(-1.0 / p.r_w, p.r_b / p.r_w),
                }
            }
            Plane::Yz => {
                let m23 = -p.l * p.m_a * c + w * p.r_b;
                Self {
                    m: Matrix2::new(m11, m23, m23, m_tilt + p.j_ax),
                    n: Vector2::new(dphi * dphi * p.l * p.m_a * s, -mgl * s),
                    j: Vector2::new(1.0 / p.r_w, p.r_b / p.r_w),
                }
            }
        }
    }

    /// Input gain `g = M^-1 J` of the ESO form `q'' = f + g u` (paper Eq. 23).
    pub fn input_gain(&self) -> Vector2<f64> {
        self.m.try_inverse().expect("planar inertia is positive definite") * self.j
    }

    /// Drift `-M^-1 N` (the known part of the ESO's total disturbance, with `d = 0`).
    pub fn drift(&self) -> Vector2<f64> {
        -(self.m.try_inverse().expect("planar inertia is positive definite") * self.n)
    }
}

/// The yaw plane `I_z phi_z'' + d_xy = b_z tau_z` (Eq. 20).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawModel {
    /// Effective yaw inertia `(3 J_w r_b^2 + 2 J_az r_w^2) / (2 r_w^2)`.
    pub inertia: f64,
    /// Input gain `-r_b / r_w`.
    pub gain: f64,
}

impl YawModel {
    /// The yaw model of the robot (state independent).
    pub fn new(p: &Params) -> Self {
        Self {
            inertia: (3.0 * p.j_w * p.r_b * p.r_b + 2.0 * p.j_az * p.r_w * p.r_w)
                / (2.0 * p.r_w * p.r_w),
            gain: -p.r_b / p.r_w,
        }
    }
}
