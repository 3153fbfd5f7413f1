//! The ballbot's physics: parameters (paper Table 1), the full 3D Euler-Lagrange model
//! `M(q) q'' + N(q, q') = J(q)^T tau` (Eq. 9), the virtual torque map (Eq. 13), the planar
//! models (Eq. 17-20), the flat maps (Eq. 84-92), the linearisation at upright rest and LQR
//! (Eq. 97-98).
//!
//! Conventions (shared by every module):
//! - `q = [x, y, phi_x, phi_y, phi_z]`: ball centre on the floor, body roll, pitch, yaw with
//!   `R = Rz(phi_z) Ry(phi_y) Rx(phi_x)` (Eq. 2);
//! - world z up; the body's centre of mass sits at the ball centre plus `R [0, 0, l]`, so
//!   `phi_y > 0` leans the top towards +x and `phi_x > 0` towards -y;
//! - the ball rolls without slip and does not spin about the vertical:
//!   `w_ball = [-y'/r_b, x'/r_b, 0]` (world axes);
//! - wheel `i = 0, 1, 2` touches the ball at `p_i = [sin a cos(i b), sin a sin(i b), cos a]`
//!   (body axes); its speed is `xi_i' = (r_b / r_w) n_i . (R^T w_ball - w_body)` with
//!   `n_i = [-cos a cos(i b), -cos a sin(i b), sin a]`.

pub mod eom;
pub mod eq98;
pub mod flat;
pub mod linear;
pub mod omega;
pub mod params;
pub mod planar;
pub mod riccati;

pub use eom::{Dynamics, State};
pub use params::{Params, ParamsError};
