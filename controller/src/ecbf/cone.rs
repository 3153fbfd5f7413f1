//! The paper's barrier on the tilt cone (Section 3.3, Eq. 58-60), `form = "paper"`.
//!
//! Safe set: `h = theta_max^2 - phi_x^2 - phi_y^2 >= 0` (the cone of Figure 3). With the ESO's
//! tilt rows `phi'' = f_phi + g_phi u` (Eq. 23):
//!
//! ```text
//! h'  = -2 (phi_x phi_x' + phi_y phi_y')
//! h'' = -2 (phi_x'^2 + phi_y'^2 + phi_x (f_phix + g_phix tau_x) + phi_y (f_phiy + g_phiy tau_y))
//! ```
//!
//! and the exponential CBF condition `h'' + l2 h' + l1 h >= 0` (Eq. 60, `K_l = [l1, l2]`) is one
//! linear inequality `a . tau_v >= c` in the three virtual torques. Its input gain `a = -2 phi g`
//! vanishes at upright, where `h'' = -2 |phi'|^2` whatever the torque (see [`super::polygon`]
//! for the form that keeps its authority).

use super::{BarrierRow, ErrorBound, Tilt};

/// `h = theta_max^2 - phi_x^2 - phi_y^2` (Eq. 58) at the tilt `phi = (phi_x, phi_y)`.
pub fn barrier(theta_max: f64, phi: [f64; 2]) -> f64 {
    theta_max * theta_max - phi[0] * phi[0] - phi[1] * phi[1]
}

/// The condition `h'' + l2 h' + l1 h >= margin` as a row in `tau_v`, at the tilts `tilts`; the
/// nominal command only enters the robust margin's gradient.
pub(super) fn row(
    theta_max: f64,
    tilts: &[Tilt; 2],
    gains: [f64; 2],
    bound: Option<&ErrorBound>,
    nominal: &[f64; 3],
) -> BarrierRow {
    let [l1, l2] = gains;
    let h = barrier(theta_max, [tilts[0].phi, tilts[1].phi]);
    let mut a = [0.0; 3];
    let mut dh = 0.0;
    let mut drift = 0.0; // h'' without the input term
    let mut margin = 0.0;
    for t in tilts {
        a[t.torque] = -2.0 * t.phi * t.g;
        dh -= 2.0 * t.phi * t.dphi;
        drift -= 2.0 * (t.dphi * t.dphi + t.phi * t.f);
        if let Some(b) = bound {
            let d_phi =
                -2.0 * (t.f + t.g * nominal[t.torque]) - 2.0 * l2 * t.dphi - 2.0 * l1 * t.phi;
            let d_rate = -4.0 * t.dphi - 2.0 * l2 * t.phi;
            let d_f = -2.0 * t.phi;
            margin += d_phi.abs() * b.tilt + d_rate.abs() * b.rate + d_f.abs() * b.disturbance;
        }
    }
    BarrierRow { a, c: margin - drift - l2 * dh - l1 * h }
}
