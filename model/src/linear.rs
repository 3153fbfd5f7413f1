//! Linearisation of the 3D model at upright rest (paper Eq. 97).
//!
//! At rest (`q' = 0`, `tau = 0`) with the body upright (`phi_x = phi_y = 0`) every term of the
//! nonlinear model is at equilibrium, and its exact first-order expansion is
//! `M(q0) dq'' + H_V dq = J(q0)^T dtau`: `N` is quadratic in `q'` (no first-order velocity
//! terms), `J^T tau` has no first-order `q` terms at `tau = 0`, and `N(q, 0) = dV/dq` whose
//! Jacobian is the Hessian of `V = m_a g l cos(phi_x) cos(phi_y)`, i.e. `-m_a g l` on the two
//! tilt angles. So the state-space model over `x = [q, q']` is
//! `A = [[0, I], [-M^-1 H_V, 0]]`, `B = [[0], [M^-1 J^T]]`, exact, not a finite difference.

use crate::Params;
use crate::eom::{Dynamics, State};
use nalgebra::{Matrix5, SMatrix, Vector5};

/// Continuous-time state matrix over `[q, q']` (10 x 10).
pub type StateMatrix = SMatrix<f64, 10, 10>;
/// Continuous-time input matrix over the three wheel torques (10 x 3).
pub type InputMatrix = SMatrix<f64, 10, 3>;

/// `(A, B)` of the 3D model linearised at upright rest at `(x, y, phi_z) = (0, 0, 0)`.
pub fn linearize_upright(params: &Params) -> (StateMatrix, InputMatrix) {
    linearize_upright_at(params, 0.0)
}

/// `(A, B)` at upright rest with yaw `phi_z` (the model does not depend on `x`, `y`).
pub fn linearize_upright_at(params: &Params, phi_z: f64) -> (StateMatrix, InputMatrix) {
    let dynamics = Dynamics::new(params);
    let rest = State { q: Vector5::new(0.0, 0.0, 0.0, 0.0, phi_z), dq: Vector5::zeros() };
    let terms = dynamics.terms(&rest);
    let m_inv = terms.m.try_inverse().expect("M(q) is positive definite for valid parameters");
    let mgl = params.m_a * params.g * params.l;
    let hessian_v = Matrix5::from_diagonal(&Vector5::new(0.0, 0.0, -mgl, -mgl, 0.0));
    let mut a = StateMatrix::zeros();
    a.fixed_view_mut::<5, 5>(0, 5).fill_with_identity();
    a.fixed_view_mut::<5, 5>(5, 0).copy_from(&(-m_inv * hessian_v));
    let mut b = InputMatrix::zeros();
    b.fixed_view_mut::<5, 3>(5, 0).copy_from(&(m_inv * terms.j.transpose()));
    (a, b)
}
