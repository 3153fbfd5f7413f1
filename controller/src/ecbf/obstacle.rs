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
//! **What it keeps for the ball.** The ball is at `pos = p_F - l_F theta`, so with the tilt
//! inside its bound `h >= 0` keeps the ball's clearance above `-l_F theta_max` (the ball runs
//! ahead of `p_F` while the body leans back to brake). The planner's tube
//! (`[planner] tracking_margin`, 0.06 m) covers the reference: its ball position keeps the
//! margin, so its `p_F` keeps `h >= margin - l_F |theta_r| > 0` for every reference tilt
//! below `margin / l_F` = 0.11 rad (`cli/tests/obstacle_barrier.rs`).
//!
//! **When it has to give.** The tilt rows and the torque limit bound the braking deceleration
//! of `p_F` (`g_eff` times the polygon's tilt), so a robot pushed towards an obstacle faster
//! than it can brake cannot meet `psi >= 0`. The obstacle rows are then relaxed, the tilt rows
//! kept hard ([`crate::qp`]): the filter flags `OBSTACLE_RELAXED` and the supervisor logs an
//! `ObstacleRelaxed` event.

use super::BarrierRow;
use crate::io::{Estimate, HalfPlane};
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
    /// `out[..obstacles.len()]`; the rest of `out` gets rows that always hold.
    pub fn rows(&self, est: &Estimate, obstacles: &[HalfPlane], out: &mut [BarrierRow]) {
        let axes = self.axes(est);
        let l = self.lambda;
        for (k, row) in out.iter_mut().enumerate() {
            let Some(o) = obstacles.get(k) else {
                *row = BarrierRow { a: [0.0; 3], c: -1.0 };
                continue;
            };
            let dot =
                |f: fn(&FlatAxis) -> f64| o.normal[0] * f(&axes[0]) + o.normal[1] * f(&axes[1]);
            let h = o.margin([axes[0].p, axes[1].p]);
            let dh = o.speed - dot(|a| a.dp);
            let ddh = -dot(|a| a.ddp);
            let dddh = -dot(|a| a.dddp);
            let mut a = [0.0; 3];
            for (n, axis) in o.normal.iter().zip(&axes) {
                a[axis.torque] = -n * axis.gain4;
            }
            let rest = 4.0 * l * dddh + 6.0 * l * l * ddh + 4.0 * l.powi(3) * dh + l.powi(4) * h;
            *row = BarrierRow { a, c: dot(|a| a.drift4) - rest };
        }
    }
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
        barrier.rows(&rest, &[wall], &mut rows);
        assert!(rows[0].holds(&[0.0; 3]), "{:?}", rows[0]);
        assert!(rows[1].holds(&[0.0; 3]) && rows[1].a == [0.0; 3], "an unused row always holds");
        // Moving at the wall at 1 m/s, 0.2 m from it: zero torque breaks the row, and the row
        // asks for a torque that tilts the body back (phi_y'' < 0, tau_y of the sign that
        // gives it).
        let mut moving = Estimate::default();
        moving.q[0] = 0.8;
        moving.dq[0] = 1.0;
        barrier.rows(&moving, &[wall], &mut rows);
        assert!(!rows[0].holds(&[0.0; 3]));
        let g = PlanarModel::at(&Params::default(), Plane::Xz, 0.0, 0.0).input_gain()[1];
        let brake = [0.0, -g.signum(), 0.0];
        assert!(rows[0].a[1] * brake[1] > 0.0, "braking raises psi: {:?}", rows[0]);
        // A wall in y: the yz plane's flat tilt is -phi_x.
        let side = HalfPlane { normal: [0.0, 1.0], offset: 0.3, speed: 0.0 };
        let mut tilted = Estimate::default();
        tilted.q[2] = 0.05; // phi_x > 0 leans towards -y: p_F moves to -y
        assert!(barrier.flat_output(&tilted)[1] < 0.0);
        barrier.rows(&tilted, &[side], &mut rows);
        assert!(rows[0].a[0] != 0.0 && rows[0].a[1] == 0.0, "{:?}", rows[0]);
    }
}
