//! The virtual torque map Omega (paper Eq. 10-13): world-axis virtual torques to wheel torques.

use crate::Params;
use nalgebra::Matrix3;

/// `Omega` of Eq. 13 for the robot's wheel geometry: `tau = Omega * tau_v`.
///
/// `Omega = W^-1` with `W[:, i] = [cos(alpha) cos(i beta), cos(alpha) sin(i beta), sin(alpha)]`,
/// the components of wheel i's axis direction: a unit virtual torque about world axis j is the
/// set of wheel torques in column j. For `alpha = 45 deg`, `beta = 120 deg` this is the printed
/// matrix `[[2 sqrt2/3, 0, sqrt2/3], [-sqrt2/3, sqrt6/3, sqrt2/3], [-sqrt2/3, -sqrt6/3, sqrt2/3]]`,
/// and with it the 3D model's input gains at upright are the planar `J_xz = [-1/r_w, r_b/r_w]`,
/// `J_yz = [1/r_w, r_b/r_w]`, `J_xy = -r_b/r_w` (paper Eq. 17-20; tested in `tests/planar.rs`).
/// Built from the geometry so that other zenith and azimuth angles work too.
pub fn omega(params: &Params) -> Matrix3<f64> {
    let (sa, ca) = params.alpha().sin_cos();
    let b = params.beta();
    let mut w = Matrix3::zeros();
    for i in 0..3 {
        let (s, c) = (i as f64 * b).sin_cos();
        w[(0, i)] = ca * c;
        w[(1, i)] = ca * s;
        w[(2, i)] = sa;
    }
    w.try_inverse().expect("wheel geometry is singular: beta must not be 0 or 180 degrees")
}

/// Inverse of [`omega`]: the virtual torques produced by a set of wheel torques.
pub fn omega_inverse(params: &Params) -> Matrix3<f64> {
    omega(params).try_inverse().expect("Omega is invertible for valid parameters")
}
