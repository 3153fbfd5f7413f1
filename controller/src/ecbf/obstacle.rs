//! The in-loop obstacle barrier: half-planes on the flat output, a fourth-order exponential CBF
//! (`[safety] filter = "tilt+obstacles"`).
//!
//! **Which point.** Eliminating the torque from a tilt plane (paper Eq. 84) leaves
//! `S1 pos'' + S2 theta'' = g l m_a theta` at small angles, with `theta` the plane's flat tilt
//! (`phi_y` in xz, `-phi_x` in yz: `model::flat::FlatMaps::tilt_sign`). The flat output
//! `F = S1 pos + S2 theta` (Eq. 87) scaled to metres is the point
//!
//! ```text
//! p_F = pos + l_F theta,   l_F = S2 / S1            (0.546 m for the paper's robot)
//! p_F'' = g_eff theta,     g_eff = g l m_a / S1     (7.58 m/s^2; Eq. 91)
//! ```
//!
//! whose acceleration is proportional to the tilt. A barrier on the ball position through the
//! torque would leave the body's unstable internal motion free; on `p_F` the torque enters only
//! through the tilt: `p_F'''' = g_eff theta'' = g_eff (f_theta + g_theta u)` with the ESO's tilt
//! row (Eq. 23).
//!
//! **The barrier.** Each obstacle comes as the half-plane `n . p_F <= d` (the obstacle's
//! supporting line moved out by the footprint radius, [`crate::io::HalfPlane`], provided by the
//! planner with every reference). With `h = d - n . p_F` and the ESO's estimates of
//! `pos, pos', theta, theta', f_theta` of both planes:
//!
//! ```text
//! h    = d - n . p_F            h'   = d' - n . (pos' + l_F theta')
//! h''  = -n . (g_eff theta)     h''' = -n . (g_eff theta')
//! h'''' = -n . (g_eff (f_theta + g_theta u))
//! psi  = (d/dt + lambda)^4 h = h'''' + 4 lambda h''' + 6 lambda^2 h'' + 4 lambda^3 h' + lambda^4 h >= 0
//! ```
//!
//! (the exponential CBF of order 4, Eq. 60's construction with all four roots at `-lambda`;
//! `d` moves at the constant rate `d'`, zero for a static obstacle). `psi >= 0` is one row
//! `a . tau_v >= c` of the safety filter's QP beside the tilt rows. Keeping the rows from a
//! state where `h` and its first three `psi` stages are non-negative keeps `h >= 0`.
//!
//! **A mover's disc.** A person (`[[planner.movers]]`) is a disc of centre `c` moving at the
//! constant velocity `v` and radius `R` (its own and the footprint). Its half-plane with the
//! normal held fixed bounds the distance from below but gives no credit for moving past the
//! disc: it is kept only by backing away along the normal, and a person walking at the robot
//! at 0.5 m/s outwalks that. Its row is instead the same exponential CBF on the distance
//! itself, `h = |r| - R` with `r = c + v t - p_F`, whose second derivative holds the
//! centripetal term `|r'_perp|^2 / |r|` (moving sideways opens the distance). The derivatives
//! come from the Taylor coefficients `r_k = r^(k) / k!` (`r_1 = v - p_F'`, `r_2 = -p_F''/2`,
//! ..., `r_4` with the input): those of `s = r . r` are `s_k = sum_j r_j . r_(k-j)`, those of
//! `sqrt(s)` follow from `q_0 = |r|`, `q_k = (s_k - sum_(j=1)^(k-1) q_j q_(k-j)) / (2 q_0)`,
//! and `h^(k) = k! q_k`. The input enters through `s_4`'s term `2 r_0 . r_4` only, so the row's
//! input coefficient is the half-plane's with `n = r_0 / |r_0|`.
//!
//! **What it keeps for the ball.** The ball is at `pos = p_F - l_F theta`, so with the tilt
//! inside its bound `h >= 0` keeps the ball's clearance above `-l_F theta_max` (the ball runs
//! ahead of `p_F` while the body leans back to brake). The planner's tube
//! (`[planner] tracking_margin`, 0.06 m) covers the reference: its ball position keeps the
//! margin, so its `p_F` keeps `h >= margin - l_F |theta_r| > 0` for every reference tilt
//! below `margin / l_F` = 0.11 rad (`cli/tests/obstacle_barrier.rs`). The planner's stage moves
//! every row out by 1 cm more than the footprint for that lead (`sim::obstacles::BALL_LEAD`),
//! within what the tube leaves the reference.
//!
//! **When it has to give.** The tilt rows and the torque limit bound the braking deceleration
//! of `p_F` (`g_eff` times the polygon's tilt), so a robot pushed towards an obstacle faster
//! than it can brake cannot meet `psi >= 0`. The obstacle rows are then relaxed, the tilt rows
//! kept hard ([`crate::qp`]): the filter flags `OBSTACLE_RELAXED` and the supervisor logs an
//! `ObstacleRelaxed` event.

use super::BarrierRow;
use crate::io::{Disc, Estimate, HalfPlane};
use crate::plane::{PLANES, PlaneIndex};
use model::Params;
use model::flat::FlatMaps;
use model::planar::{PlanarModel, Plane};

/// One plane's constants of the flat output.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FlatPlane {
    plane: Plane,
    /// `l_F = S2 / S1` \[m\].
    lever: f64,
    /// `g_eff = g l m_a / S1` \[m/s^2\].
    g_eff: f64,
    /// The flat tilt's sign from the model's angle.
    sign: f64,
}

/// The obstacle barrier of a robot: the flat output's constants and the rate `lambda`.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleBarrier {
    params: Params,
    planes: [FlatPlane; 2],
    lambda: f64,
}

/// The flat output's state along one world axis at the estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct FlatAxis {
    p: f64,
    dp: f64,
    ddp: f64,
    dddp: f64,
    /// `p''''` without the input term, and its input coefficient.
    drift4: f64,
    gain4: f64,
    torque: usize,
}

impl ObstacleBarrier {
    /// The barrier of the robot `params` with all four roots of the exponential CBF at
    /// `-lambda` (`[safety] obstacle_rate`, validated by the caller).
    pub fn new(params: &Params, lambda: f64) -> Self {
        let flat = |plane| {
            let maps = FlatMaps::new(params, plane);
            FlatPlane {
                plane,
                lever: maps.s2 / maps.s1,
                g_eff: maps.mgl / maps.s1,
                sign: FlatMaps::tilt_sign(plane),
            }
        };
        Self { params: *params, planes: PLANES.map(flat), lambda }
    }

    /// `l_F` of the xz plane \[m\].
    pub fn lever(&self) -> f64 {
        self.planes[0].lever
    }

    /// The flat output `p_F = [p_x, p_y]` at the estimate.
    pub fn flat_output(&self, est: &Estimate) -> [f64; 2] {
        let axes = self.axes(est);
        [axes[0].p, axes[1].p]
    }

    /// Per world axis (x, y): the flat output's derivatives at the estimate.
    fn axes(&self, est: &Estimate) -> [FlatAxis; 2] {
        self.planes.map(|fp| {
            let i = PlaneIndex::of(fp.plane);
            let (theta, dtheta) = (fp.sign * est.q[i.tilt], fp.sign * est.dq[i.tilt]);
            let g = PlanarModel::at(&self.params, fp.plane, est.q[i.tilt], est.dq[i.tilt])
                .input_gain()[1];
            FlatAxis {
                p: est.q[i.pos] + fp.lever * theta,
                dp: est.dq[i.pos] + fp.lever * dtheta,
                ddp: fp.g_eff * theta,
                dddp: fp.g_eff * dtheta,
                drift4: fp.g_eff * fp.sign * est.disturbance[i.f + 1],
                gain4: fp.g_eff * fp.sign * g,
                torque: i.torque,
            }
        })
    }

    /// The rows `psi >= 0` of the half-planes `obstacles` at the estimate, written into
    /// `out[..obstacles.len()]`, a row with a mover's disc in `discs` (same index) taken on the
    /// distance to the disc (the module's "A mover's disc"); the rest of `out` gets rows that
    /// always hold.
    pub fn rows(
        &self,
        est: &Estimate,
        obstacles: &[HalfPlane],
        discs: &[Option<Disc>],
        out: &mut [BarrierRow],
    ) {
        let axes = self.axes(est);
        for (k, row) in out.iter_mut().enumerate() {
            *row = match obstacles.get(k) {
                None => BarrierRow { a: [0.0; 3], c: -1.0 },
                Some(o) => discs
                    .get(k)
                    .copied()
                    .flatten()
                    .and_then(|d| self.disc_row(&axes, &d))
                    .unwrap_or_else(|| self.plane_row(&axes, o)),
            };
        }
    }

    /// `psi >= 0` for the half-plane `o` (its normal fixed, its offset moving at `d'`).
    fn plane_row(&self, axes: &[FlatAxis; 2], o: &HalfPlane) -> BarrierRow {
        let dot = |f: fn(&FlatAxis) -> f64| o.normal[0] * f(&axes[0]) + o.normal[1] * f(&axes[1]);
        let h = o.margin([axes[0].p, axes[1].p]);
        let derivatives = [h, o.speed - dot(|a| a.dp), -dot(|a| a.ddp), -dot(|a| a.dddp)];
        self.row(axes, o.normal, -dot(|a| a.drift4), derivatives)
    }

    /// `psi >= 0` for the distance `h = |c + v t - p_F| - R` to the disc `disc` (see the
    /// module's doc); `None` at the disc's centre, where the distance has no derivative.
    fn disc_row(&self, axes: &[FlatAxis; 2], disc: &Disc) -> Option<BarrierRow> {
        let (normal, [h, dh, ddh, dddh, drift4]) = distance_derivatives(axes, disc)?;
        Some(self.row(axes, normal, drift4, [h, dh, ddh, dddh]))
    }

    /// The row `a . tau_v >= c` of `psi = h'''' + 4 lambda h''' + 6 lambda^2 h'' +
    /// 4 lambda^3 h' + lambda^4 h >= 0` from `[h, h', h'', h''']` and `h''''` without the input
    /// (`drift4`); the input moves `h''''` by `-n . (g_eff g_theta u)` along `normal`.
    fn row(
        &self,
        axes: &[FlatAxis; 2],
        normal: [f64; 2],
        drift4: f64,
        [h, dh, ddh, dddh]: [f64; 4],
    ) -> BarrierRow {
        let l = self.lambda;
        let mut a = [0.0; 3];
        for (n, axis) in normal.iter().zip(axes) {
            a[axis.torque] = -n * axis.gain4;
        }
        let rest = 4.0 * l * dddh + 6.0 * l * l * ddh + 4.0 * l.powi(3) * dh + l.powi(4) * h;
        BarrierRow { a, c: -drift4 - rest }
    }
}

/// The unit normal `n = r / |r|` from the flat output towards the disc's centre and the
/// distance's `[h, h', h'', h''', h'''']` (`h''''` without the input) by the Taylor
/// recurrences of the module's doc; `None` at the centre.
fn distance_derivatives(axes: &[FlatAxis; 2], disc: &Disc) -> Option<([f64; 2], [f64; 5])> {
    // Per axis the Taylor coefficients r_0..r_4 of r = c + v t - p_F (r_4 without input).
    let r = |j: usize| {
        let a = &axes[j];
        [
            disc.centre[j] - a.p,
            disc.velocity[j] - a.dp,
            -a.ddp / 2.0,
            -a.dddp / 6.0,
            -a.drift4 / 24.0,
        ]
    };
    let (x, y) = (r(0), r(1));
    let s = |k: usize| (0..=k).map(|j| x[j] * x[k - j] + y[j] * y[k - j]).sum::<f64>();
    let q0 = s(0).sqrt();
    if q0 == 0.0 {
        return None;
    }
    let mut q = [q0, 0.0, 0.0, 0.0, 0.0];
    for k in 1..=4 {
        let cross: f64 = (1..k).map(|j| q[j] * q[k - j]).sum();
        q[k] = (s(k) - cross) / (2.0 * q0);
    }
    let normal = [x[0] / q0, y[0] / q0];
    Some((normal, [q0 - disc.radius, q[1], 2.0 * q[2], 6.0 * q[3], 24.0 * q[4]]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flat_outputs_acceleration_is_the_tilts_in_the_planar_model() {
        // p_F'' = pos'' + l_F theta'' must not depend on the torque at upright, and equal
        // g_eff theta to first order (Eq. 84): check both with the linearised planar model.
        let params = Params::default();
        let barrier = ObstacleBarrier::new(&params, 2.0);
        for fp in barrier.planes {
            let model = PlanarModel::at(&params, fp.plane, 0.0, 0.0);
            let g = model.input_gain();
            // pos'' = g[0] u, theta'' = sign g[1] u at zero tilt.
            assert!((g[0] + fp.lever * fp.sign * g[1]).abs() < 1e-12, "{:?}", fp.plane);
            let phi = 1e-4;
            let drift = PlanarModel::at(&params, fp.plane, phi, 0.0).drift();
            let ddp = drift[0] + fp.lever * fp.sign * drift[1];
            assert!((ddp - fp.g_eff * fp.sign * phi).abs() < 1e-6 * ddp.abs(), "{:?}", fp.plane);
        }
        assert!((barrier.lever() - 0.546).abs() < 1e-3, "l_F = {}", barrier.lever());
        assert!((barrier.planes[0].g_eff - 7.58).abs() < 1e-2);
    }

    #[test]
    fn a_robot_at_rest_away_from_the_line_needs_no_torque_and_one_moving_at_it_brakes() {
        let barrier = ObstacleBarrier::new(&Params::default(), 2.0);
        let wall = HalfPlane { normal: [1.0, 0.0], offset: 1.0, speed: 0.0 };
        let mut rows = [BarrierRow::default(); 2];
        let rest = Estimate::default();
        barrier.rows(&rest, &[wall], &[], &mut rows);
        assert!(rows[0].holds(&[0.0; 3]), "{:?}", rows[0]);
        assert!(rows[1].holds(&[0.0; 3]) && rows[1].a == [0.0; 3], "an unused row always holds");
        // Moving at the wall at 1 m/s, 0.2 m from it: zero torque breaks the row, and the row
        // asks for a torque that tilts the body back (phi_y'' < 0, tau_y of the sign that
        // gives it).
        let mut moving = Estimate::default();
        moving.q[0] = 0.8;
        moving.dq[0] = 1.0;
        barrier.rows(&moving, &[wall], &[], &mut rows);
        assert!(!rows[0].holds(&[0.0; 3]));
        let g = PlanarModel::at(&Params::default(), Plane::Xz, 0.0, 0.0).input_gain()[1];
        let brake = [0.0, -g.signum(), 0.0];
        assert!(rows[0].a[1] * brake[1] > 0.0, "braking raises psi: {:?}", rows[0]);
        // A wall in y: the yz plane's flat tilt is -phi_x.
        let side = HalfPlane { normal: [0.0, 1.0], offset: 0.3, speed: 0.0 };
        let mut tilted = Estimate::default();
        tilted.q[2] = 0.05; // phi_x > 0 leans towards -y: p_F moves to -y
        assert!(barrier.flat_output(&tilted)[1] < 0.0);
        barrier.rows(&tilted, &[side], &[], &mut rows);
        assert!(rows[0].a[0] != 0.0 && rows[0].a[1] == 0.0, "{:?}", rows[0]);
    }

    /// Flat axes with the given `[p, p', p'', p''', p'''']` per axis (no input gain).
    fn axes_of(x: [f64; 5], y: [f64; 5]) -> [FlatAxis; 2] {
        let axis = |v: [f64; 5], torque| FlatAxis {
            p: v[0],
            dp: v[1],
            ddp: v[2],
            dddp: v[3],
            drift4: v[4],
            gain4: 1.0,
            torque,
        };
        [axis(x, 1), axis(y, 0)]
    }

    #[test]
    fn a_discs_distance_derivatives_are_those_of_the_distance_along_the_path() {
        // p_F(t) the quartic with these derivatives, the disc's centre moving at constant
        // velocity: the recurrences must give the derivatives of |c + v t - p_F(t)| - R, checked
        // against central differences of that function.
        let (x, y) = ([0.3, 0.4, -0.7, 1.1, -2.0], [-0.2, -0.3, 0.5, 0.9, 3.0]);
        let disc = Disc { centre: [1.2, 0.6], radius: 0.45, velocity: [-0.4, 0.1] };
        let (normal, d) = distance_derivatives(&axes_of(x, y), &disc).unwrap();
        let at = |v: &[f64; 5], t: f64| {
            v[0] + v[1] * t + v[2] * t * t / 2.0 + v[3] * t.powi(3) / 6.0 + v[4] * t.powi(4) / 24.0
        };
        let h = |t: f64| {
            let rx = disc.centre[0] + disc.velocity[0] * t - at(&x, t);
            let ry = disc.centre[1] + disc.velocity[1] * t - at(&y, t);
            rx.hypot(ry) - disc.radius
        };
        let e = 1e-2;
        let fd = [
            h(0.0),
            (h(e) - h(-e)) / (2.0 * e),
            (h(e) - 2.0 * h(0.0) + h(-e)) / (e * e),
            (h(2.0 * e) - 2.0 * h(e) + 2.0 * h(-e) - h(-2.0 * e)) / (2.0 * e.powi(3)),
            (h(2.0 * e) - 4.0 * h(e) + 6.0 * h(0.0) - 4.0 * h(-e) + h(-2.0 * e)) / e.powi(4),
        ];
        for (k, (exact, approx)) in d.iter().zip(fd).enumerate() {
            assert!(
                (exact - approx).abs() < 2e-3 * (1.0 + exact.abs()),
                "h^({k}): {exact} vs {approx}"
            );
        }
        let r: [f64; 2] = [1.2 - 0.3, 0.6 + 0.2];
        let len = r[0].hypot(r[1]);
        assert!((normal[0] - r[0] / len).abs() < 1e-12 && (normal[1] - r[1] / len).abs() < 1e-12);
    }

    #[test]
    fn moving_straight_at_a_disc_its_row_is_the_half_planes_and_moving_past_it_asks_less() {
        let barrier = ObstacleBarrier::new(&Params::default(), 2.0);
        let disc = Disc { centre: [1.0, 0.0], radius: 0.5, velocity: [0.0, 0.0] };
        let plane = HalfPlane::separating(&disc, [0.0, 0.0]).unwrap();
        let rows = |dq: [f64; 2]| {
            let mut est = Estimate::default();
            (est.dq[0], est.dq[1]) = (dq[0], dq[1]);
            let (mut by_disc, mut by_plane) = ([BarrierRow::default()], [BarrierRow::default()]);
            barrier.rows(&est, &[plane], &[Some(disc)], &mut by_disc);
            barrier.rows(&est, &[plane], &[], &mut by_plane);
            (by_disc[0], by_plane[0])
        };
        let (disc_row, plane_row) = rows([0.4, 0.0]);
        assert_eq!(disc_row.a, plane_row.a);
        assert!((disc_row.c - plane_row.c).abs() < 1e-12, "{disc_row:?} {plane_row:?}");
        // Passing it sideways: the centripetal term |v|^2 / |r| opens the distance.
        let (disc_row, plane_row) = rows([0.0, 0.4]);
        assert_eq!(disc_row.a, plane_row.a);
        let credit = 6.0 * 4.0 * 0.4f64.powi(2) / 1.0;
        assert!(disc_row.c < plane_row.c - 0.9 * credit, "{disc_row:?} {plane_row:?}");
    }
}
