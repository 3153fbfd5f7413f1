//! The tilt barrier that keeps its authority at upright: linear barriers on the sides of a
//! polygon inscribed in the tilt cone, each with a braking term (our form; the paper's is
//! [`super::cone`]).
//!
//! The paper's `h = theta_max^2 - |phi|^2` (Eq. 58) has the gradient `-2 phi`, which vanishes
//! at upright: there its ECBF condition (Eq. 60) reads `-2 |phi'|^2 + l1 theta_max^2 >= 0`,
//! which no torque changes, so the hard QP is infeasible whenever the body crosses upright
//! faster than `theta_max sqrt(l1 / 2)`. Here the cone is replaced by the `K`-gon inscribed in
//! it, `P = {phi : n_k . phi <= c}` with `n_k = (cos 2 pi k / K, sin 2 pi k / K)` in the
//! `(phi_x, phi_y)` plane and `c = theta_max cos(pi / K)` (so `P` lies inside the cone), and
//! each side gets the barrier
//!
//! ```text
//! h_k   = c - n_k . phi                              (linear: h_k'' has the input term -n_k . G u)
//! h_k^b = h_k - max(0, v_k)^2 / (2 a),  v_k = n_k . phi'          (braking, on the sides the
//!                                                                  body moves towards)
//! psi_k = h_k'' + l2 h_k' + l1 h_k^b >= 0                         (Eq. 60 with h_k^b for h)
//! ```
//!
//! With the ESO's tilt rows `phi'' = f + G u` (Eq. 23, `G = diag(g_x, g_y)` the planar models'
//! input gains at the estimated tilts, `u = (tau_x, tau_y)`), `psi_k >= margin_k` is the row
//!
//! ```text
//! -(n_kx g_x) tau_x - (n_ky g_y) tau_y >= margin_k + n_k . f + l2 v_k - l1 h_k^b
//! ```
//!
//! whose input coefficient has the norm `>= min(|g_x|, |g_y|) > 0` at every state: the barrier
//! never loses its authority. The braking term makes a side's condition bite earlier the faster
//! the body moves towards it: `h_k^b >= 0` says the body can still stop before the side with the
//! tilt deceleration `a` ([`braking_deceleration`]: half the tilt acceleration the torque limit
//! gives in the weakest direction, less gravity's at the cone's edge, so that the other half
//! stays for the law and the yaw).
//!
//! **Feasibility of the hard QP.** Let `u_in` be the radius of the largest disc of tilt torques
//! `(tau_x, tau_y)` with `tau_z = 0` inside the wheel torque limit, `g_min = min(|g_x|, |g_y|)`
//! over the cone, and take the tilt acceleration `A0 = -l1 phi - l2 phi'`. It satisfies row `k`
//! with the slack
//!
//! ```text
//! psi_k(A0) - margin_k = l1 (c - max(0, v_k)^2 / (2 a)) - margin_k
//! ```
//!
//! (`h_k'' = -n_k . A0 = l1 n_k . phi + l2 v_k`, the rest cancels), and it is reached with the
//! torque `u = G^-1 (A0 - f)`, inside the limit when `|A0| + |f| <= g_min u_in`. So the QP has a
//! solution at every estimate with
//!
//! 1. `|phi'| <= sqrt(2 a c)` (then `max(0, v_k)^2 <= 2 a c` for every side),
//! 2. `l1 |phi| + l2 |phi'| + |f| <= g_min u_in`,
//! 3. `margin_k <= l1 (c - max(0, v_k)^2 / (2 a))` (always, with the robust margin off),
//!
//! whatever the tilt, inside or outside the polygon. For the paper's robot, `theta_max = 0.1`,
//! `tau_max = 10` N m, `K = 16` and `K_l = [10, 10]`: `a = 121` rad/s^2, condition 1 is
//! `|phi'| <= 4.9` rad/s, and condition 2 holds there for every `|f| <= 200` rad/s^2 (gravity
//! at the cone's edge is 5.3 rad/s^2): `tests::the_hard_qp_is_feasible_where_the_proof_says`.
//! Every row at the solution also holds for the true state up to the robust margin
//! (Theorem 3's Lipschitz bound, as in [`super::cone`]).

use super::{BarrierRow, ErrorBound, Tilt};
use crate::ControlError;
use crate::torque::TorqueMap;
use model::Params;
use model::planar::{PlanarModel, Plane};

/// The most sides a polygon may have (rows of the QP).
pub const MAX_SIDES: usize = 32;

/// The polygon's sides and braking deceleration.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// Outward normals `n_k` in the `(phi_x, phi_y)` plane.
    normals: Vec<[f64; 2]>,
    /// Distance `c = theta_max cos(pi / K)` of every side from upright \[rad\].
    offset: f64,
    /// Braking deceleration `a` \[rad/s^2\].
    braking: f64,
}

/// The braking deceleration `a = g_min u_in / 2 - f_edge` \[rad/s^2\]: half the tilt
/// acceleration the torque limit gives in the weakest direction (`g_min` the smaller planar
/// input gain over the cone, `u_in` the tilt torque disc of [`tilt_torque_radius`]) less
/// gravity's at the cone's edge (`f_edge`), refused when it is not positive (a torque limit too
/// small to hold the robot at the edge of its cone).
pub fn braking_deceleration(
    params: &Params,
    theta_max: f64,
    torque: &TorqueMap,
) -> Result<f64, ControlError> {
    let gain = |plane, phi| PlanarModel::at(params, plane, phi, 0.0).input_gain()[1].abs();
    let g_min = [Plane::Xz, Plane::Yz]
        .into_iter()
        .flat_map(|plane| [gain(plane, 0.0), gain(plane, theta_max)])
        .fold(f64::INFINITY, f64::min);
    let f_edge = [Plane::Xz, Plane::Yz]
        .into_iter()
        .map(|plane| PlanarModel::at(params, plane, theta_max, 0.0).drift()[1].abs())
        .fold(0.0, f64::max);
    let a = 0.5 * g_min * tilt_torque_radius(torque) - f_edge;
    if a.is_finite() && a > 0.0 {
        Ok(a)
    } else {
        Err(ControlError::InvalidConfig {
            field: "tau_max",
            value: torque.tau_max(),
            rule: "too small to hold the body at the tilt bound (no braking deceleration left)",
        })
    }
}

/// `u_in`: the radius of the largest disc of tilt torques `(tau_x, tau_y)` (with `tau_z = 0`)
/// whose wheel torques `Omega tau_v` are all within the limit \[N m\].
pub fn tilt_torque_radius(torque: &TorqueMap) -> f64 {
    let omega = torque.omega();
    let widest = (0..3).map(|i| omega[(i, 0)].hypot(omega[(i, 1)])).fold(0.0, f64::max);
    torque.tau_max() / widest
}

impl Polygon {
    /// The `sides`-gon inscribed in the cone of half-angle `theta_max` (sides validated by the
    /// caller) with braking deceleration `braking`.
    pub fn new(theta_max: f64, sides: usize, braking: f64) -> Self {
        let k = sides as f64;
        let normals = (0..sides)
            .map(|i| {
                let (s, c) = (std::f64::consts::TAU * i as f64 / k).sin_cos();
                [c, s]
            })
            .collect();
        Self { normals, offset: theta_max * (std::f64::consts::PI / k).cos(), braking }
    }

    /// Number of sides (rows).
    pub fn sides(&self) -> usize {
        self.normals.len()
    }

    /// The distance `c` of every side from upright \[rad\].
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The largest robust margin of a side with the body at rest relative to it (`v_k <= 0`):
    /// by condition 3 of the module doc it must stay below `l1 c`, or opposite sides cannot be
    /// met at once.
    pub fn largest_margin(&self, gains: [f64; 2], bound: &ErrorBound) -> f64 {
        let [l1, l2] = gains;
        let per_unit = l1 * bound.tilt + l2 * bound.rate + bound.disturbance;
        self.normals.iter().map(|n| (n[0].abs() + n[1].abs()) * per_unit).fold(0.0, f64::max)
    }

    /// The braking deceleration `a` \[rad/s^2\].
    pub fn braking(&self) -> f64 {
        self.braking
    }

    /// The rows `psi_k >= margin_k` of every side (module doc), at the tilts `tilts` (x then
    /// y); `gains` are `K_l`, `bound` the robust margin's error bounds when on.
    pub(super) fn rows(
        &self,
        tilts: &[Tilt; 2],
        gains: [f64; 2],
        bound: Option<&ErrorBound>,
        out: &mut [BarrierRow],
    ) {
        let [l1, l2] = gains;
        for (n, row) in self.normals.iter().zip(out.iter_mut()) {
            let mut a = [0.0; 3];
            let (mut p, mut v, mut f) = (0.0, 0.0, 0.0);
            for (ni, t) in n.iter().zip(tilts) {
                a[t.torque] = -ni * t.g;
                p += ni * t.phi;
                v += ni * t.dphi;
                f += ni * t.f;
            }
            let approach = v.max(0.0);
            let h_b = self.offset - p - approach * approach / (2.0 * self.braking);
            let margin = bound.map_or(0.0, |b| {
                // |d psi / d z| over z = (phi, phi', f) of each tilt, times z's error bound.
                n.iter()
                    .map(|ni| {
                        let ni = ni.abs();
                        l1 * ni * b.tilt
                            + (l2 + l1 * approach / self.braking) * ni * b.rate
                            + ni * b.disturbance
                    })
                    .sum::<f64>()
            });
            *row = BarrierRow { a, c: margin + f + l2 * v - l1 * h_b };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BarrierForm, EcbfConfig};
    use crate::ecbf::Ecbf;
    use crate::io::Estimate;
    use crate::qp::{FilterOutcome, SafetyFilter};

    const THETA_MAX: f64 = 0.1;

    fn filter_of(form: BarrierForm) -> (Ecbf, SafetyFilter, TorqueMap) {
        let params = Params::default();
        let torque = TorqueMap::new(&params, 10.0);
        let config = EcbfConfig { form, ..EcbfConfig::default() };
        let ecbf = Ecbf::new(&params, THETA_MAX, &config, &torque).unwrap();
        let qp = SafetyFilter::new(torque, None, ecbf.row_count(), 0).unwrap();
        (ecbf, qp, torque)
    }

    fn estimate(phi: [f64; 2], dphi: [f64; 2], f: [f64; 2]) -> Estimate {
        let mut est = Estimate::default();
        (est.q[2], est.q[3]) = (phi[0], phi[1]);
        (est.dq[2], est.dq[3]) = (dphi[0], dphi[1]);
        (est.disturbance[3], est.disturbance[1]) = (f[0], f[1]);
        est
    }

    fn project(ecbf: &Ecbf, qp: &mut SafetyFilter, est: &Estimate, nominal: [f64; 3]) -> [f64; 3] {
        let mut rows = vec![BarrierRow::default(); ecbf.row_count()];
        ecbf.rows(est, &nominal, &mut rows);
        let out = qp.filter(&nominal, &rows);
        assert!(
            !matches!(out.outcome, FilterOutcome::Fallback { .. }),
            "infeasible at {est:?}: {:?}",
            out.outcome
        );
        for row in &rows {
            let lhs: f64 = row.a.iter().zip(&out.tau_v).map(|(a, t)| a * t).sum();
            assert!(lhs >= row.c - 1e-7 * (1.0 + row.c.abs()), "row {row:?} at {est:?}");
        }
        out.tau_v
    }

    #[test]
    fn crossing_upright_at_1_rad_per_s_needs_under_1_nm_in_every_direction() {
        let (ecbf, mut qp, _) = filter_of(BarrierForm::Polygon);
        for i in 0..16 {
            let (s, c) = (std::f64::consts::TAU * i as f64 / 16.0).sin_cos();
            let est = estimate([0.0; 2], [c, s], [0.0; 2]);
            let tau = project(&ecbf, &mut qp, &est, [0.0; 3]);
            let size = tau.iter().map(|t| t * t).sum::<f64>().sqrt();
            assert!(size <= 1.0, "direction {i}: |tau_v| = {size}");
            assert!(size > 0.1, "direction {i}: the rows must brake ({size})");
        }
        // The paper's cone has no authority there: its hard QP is infeasible.
        let (cone, mut qp, _) = filter_of(BarrierForm::Paper);
        let mut row = [BarrierRow::default()];
        cone.rows(&estimate([0.0; 2], [1.0, 0.0], [0.0; 2]), &[0.0; 3], &mut row);
        assert_eq!(row[0].a, [0.0; 3], "the cone's input term vanishes at upright");
        let out = qp.filter(&[0.0; 3], &row);
        assert!(matches!(out.outcome, FilterOutcome::Fallback { .. }), "{out:?}");
    }

    #[test]
    fn the_hard_qp_is_feasible_where_the_proof_says() {
        let (ecbf, mut qp, torque) = filter_of(BarrierForm::Polygon);
        let polygon = ecbf.polygon().unwrap();
        let (a, c) = (polygon.braking(), polygon.offset());
        let rate_bound = (2.0 * a * c).sqrt();
        assert!((120.0..130.0).contains(&a), "the module doc's figure: a = {a}");
        assert!((4.85..5.0).contains(&rate_bound), "and |phi'| <= {rate_bound}");
        let params = Params::default();
        let g_min = [Plane::Xz, Plane::Yz]
            .map(|p| PlanarModel::at(&params, p, THETA_MAX, 0.0).input_gain()[1].abs())
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        let authority = g_min * tilt_torque_radius(&torque);
        // A deterministic sweep of tilts (inside and outside the polygon), rates up to the
        // bound, disturbances up to 200 rad/s^2 and nominal commands, where condition 2 holds.
        let mut cases = 0;
        for i in 0..24 {
            let angle = std::f64::consts::TAU * i as f64 / 24.0;
            for &tilt in &[0.0, 0.05, 0.092, 0.098, 0.1, 0.12] {
                for j in 0..12 {
                    let rate_angle = std::f64::consts::TAU * j as f64 / 12.0 + 0.1;
                    for &rate in &[0.5, 2.0, rate_bound] {
                        for &(f, nominal) in &[(0.0, 0.0), (200.0, 3.0), (-100.0, -5.0)] {
                            let phi = [tilt * angle.cos(), tilt * angle.sin()];
                            let dphi = [rate * rate_angle.cos(), rate * rate_angle.sin()];
                            if 10.0 * tilt + 10.0 * rate + f64::abs(f) > authority {
                                continue;
                            }
                            let est = estimate(phi, dphi, [f * 0.6, f * 0.8]);
                            project(&ecbf, &mut qp, &est, [nominal, -nominal, 0.5]);
                            cases += 1;
                        }
                    }
                }
            }
        }
        assert!(cases > 3000, "{cases}");
    }

    /// The smallest `h_k` at the tilt `phi`: the distance to the nearest side (negative
    /// outside).
    fn distance(polygon: &Polygon, phi: [f64; 2]) -> f64 {
        polygon
            .normals
            .iter()
            .map(|n| polygon.offset - n[0] * phi[0] - n[1] * phi[1])
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_polygon_lies_inside_the_cone_and_touches_it_at_its_vertices() {
        let polygon = Polygon::new(THETA_MAX, 8, 100.0);
        for i in 0..8 {
            let angle = std::f64::consts::TAU * (i as f64 + 0.5) / 8.0;
            let vertex = [THETA_MAX * angle.cos(), THETA_MAX * angle.sin()];
            assert!(distance(&polygon, vertex).abs() < 1e-15, "vertex {i}");
        }
        assert!(
            (distance(&polygon, [0.0; 2]) - THETA_MAX * (std::f64::consts::PI / 8.0).cos()).abs()
                < 1e-15
        );
        assert!(distance(&polygon, [0.2, 0.0]) < 0.0);
    }
}
