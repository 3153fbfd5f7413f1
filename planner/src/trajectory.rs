//! The dense reference: closed-form flat trajectories turned into positions, tilts, their
//! derivatives and feedforward torques at any instant (Eq. 90-92).
//!
//! A trajectory is a sequence of pieces (one for Algorithm 1, one per waypoint segment for
//! Algorithm 2), each a uniform grid with a knot state and a constant snap per segment of both
//! axes. Sampling evaluates the quartic of the segment and maps it through the model's
//! [`model::flat::FlatMaps`], so the reference is exact at any rate, the control rate included.

use crate::flat_chain::{PlaneConsts, Quantity, evaluate};
use crate::geometry::Point;
use crate::lp::AxisSolution;
use model::flat::FlatState;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One grid of the trajectory: both axes' flat variables on `segments` steps of `step_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// Time at which the piece starts \[s\].
    pub start_s: f64,
    /// Grid step \[s\].
    pub step_s: f64,
    /// Flat variables of the x axis (xz plane) and y axis (yz plane).
    pub axes: [AxisSolution; 2],
}

impl Piece {
    fn segments(&self) -> usize {
        self.axes[0].snap.len()
    }

    /// Duration of the piece \[s\].
    pub fn duration_s(&self) -> f64 {
        self.step_s * self.segments() as f64
    }
}

/// The planned trajectory at one instant: the two planes' flat outputs and their tilt, rates,
/// accelerations and feedforward torques, by name (a row of `reference.csv`), in the model's
/// conventions (`phi_y > 0` leans to +x, `phi_x > 0` leans to -y). The lockstep's reference in
/// the 3D coordinates, yaw included, is `controller::Reference`, made from this by
/// `sim::reference`; on the bus it is `samples::Reference`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TrajectorySample {
    /// Time \[s\].
    pub t: f64,
    /// Position x \[m\].
    pub x: f64,
    /// Position y \[m\].
    pub y: f64,
    /// Roll `phi_x` \[rad\].
    pub phi_x: f64,
    /// Pitch `phi_y` \[rad\].
    pub phi_y: f64,
    /// Velocity x \[m/s\].
    pub vx: f64,
    /// Velocity y \[m/s\].
    pub vy: f64,
    /// Roll rate \[rad/s\].
    pub dphi_x: f64,
    /// Pitch rate \[rad/s\].
    pub dphi_y: f64,
    /// Acceleration x \[m/s^2\].
    pub ax: f64,
    /// Acceleration y \[m/s^2\].
    pub ay: f64,
    /// Roll acceleration \[rad/s^2\].
    pub ddphi_x: f64,
    /// Pitch acceleration \[rad/s^2\].
    pub ddphi_y: f64,
    /// Feedforward virtual torque about x (yz plane) \[N m\] (Eq. 92).
    pub tau_x: f64,
    /// Feedforward virtual torque about y (xz plane) \[N m\] (Eq. 92).
    pub tau_y: f64,
}

/// Column names of [`Trajectory::to_csv`], in order.
pub const CSV_HEADER: &str =
    "t,x,y,phi_x,phi_y,vx,vy,dphi_x,dphi_y,ax,ay,ddphi_x,ddphi_y,tau_x,tau_y";

impl TrajectorySample {
    fn from_planes(t: f64, x: FlatState, y: FlatState) -> Self {
        Self {
            t,
            x: x.pos,
            y: y.pos,
            phi_x: y.phi,
            phi_y: x.phi,
            vx: x.vel,
            vy: y.vel,
            dphi_x: y.dphi,
            dphi_y: x.dphi,
            ax: x.acc,
            ay: y.acc,
            ddphi_x: y.ddphi,
            ddphi_y: x.ddphi,
            tau_x: y.torque,
            tau_y: x.torque,
        }
    }

    fn csv_row(&self, out: &mut String) {
        let v = [
            self.t,
            self.x,
            self.y,
            self.phi_x,
            self.phi_y,
            self.vx,
            self.vy,
            self.dphi_x,
            self.dphi_y,
            self.ax,
            self.ay,
            self.ddphi_x,
            self.ddphi_y,
            self.tau_x,
            self.tau_y,
        ];
        let row: Vec<String> = v.iter().map(|x| format!("{x:.9e}")).collect();
        let _ = writeln!(out, "{}", row.join(","));
    }
}

/// A planned reference: consecutive pieces on one time line starting at `t = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    planes: [PlaneConsts; 2],
    pieces: Vec<Piece>,
}

impl Trajectory {
    /// A trajectory from pieces that follow each other in time (the first starts at 0).
    pub fn new(planes: [PlaneConsts; 2], pieces: Vec<Piece>) -> Self {
        assert!(!pieces.is_empty(), "a trajectory has at least one piece");
        Self { planes, pieces }
    }

    /// The pieces, in time order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The plane constants the trajectory was planned with.
    pub fn planes(&self) -> &[PlaneConsts; 2] {
        &self.planes
    }

    /// Arrival time \[s\].
    pub fn duration(&self) -> f64 {
        let last = self.pieces.last().expect("non-empty");
        last.start_s + last.duration_s()
    }

    /// Flat derivatives `[p, .., p'''']` of both axes at `t`, inside the trajectory.
    fn flat_at(&self, t: f64) -> [[f64; 5]; 2] {
        let i = self.pieces.partition_point(|p| p.start_s <= t).saturating_sub(1);
        let piece = &self.pieces[i];
        let local = t - piece.start_s;
        let k = ((local / piece.step_s).floor().max(0.0) as usize).min(piece.segments() - 1);
        let tau = local - k as f64 * piece.step_s;
        std::array::from_fn(|a| {
            let ax = &piece.axes[a];
            evaluate(&ax.knots[k], ax.snap[k], tau)
        })
    }

    /// The reference at time `t`. Before 0 it holds the start pose, after [`Self::duration`]
    /// the final pose at rest (zero rates, zero torque).
    pub fn sample(&self, t: f64) -> TrajectorySample {
        let flat = if t < 0.0 || t > self.duration() {
            let piece =
                if t < 0.0 { &self.pieces[0] } else { self.pieces.last().expect("non-empty") };
            piece.axes.each_ref().map(|a| {
                let z = if t < 0.0 { a.knots[0] } else { *a.knots.last().expect("knots") };
                [z[0], 0.0, 0.0, 0.0, 0.0]
            })
        } else {
            self.flat_at(t)
        };
        Self::sample_flat(&self.planes, t, flat)
    }

    /// The reference at time `t` of robot planes `planes` whose flat derivatives
    /// `[p, .., p'''']` per axis are `flat`, through the flat maps (Eq. 90-92).
    pub fn sample_flat(planes: &[PlaneConsts; 2], t: f64, flat: [[f64; 5]; 2]) -> TrajectorySample {
        let [x, y] = std::array::from_fn(|a| {
            let k = &planes[a];
            let s1 = k.maps.s1;
            k.maps.state(flat[a].map(|v| v * s1))
        });
        TrajectorySample::from_planes(t, x, y)
    }

    /// Samples at `t = 0, period, 2 period, ...` up to the first instant at or after arrival.
    pub fn dense(&self, period: f64) -> Vec<TrajectorySample> {
        let n = (self.duration() / period).ceil() as usize;
        (0..=n).map(|i| self.sample(i as f64 * period)).collect()
    }

    /// The dense reference at `period` as CSV with header [`CSV_HEADER`].
    pub fn to_csv(&self, period: f64) -> String {
        let mut out = String::from(CSV_HEADER);
        out.push('\n');
        for s in self.dense(period) {
            s.csv_row(&mut out);
        }
        out
    }

    /// The Bernstein coefficients of the position on every segment, in time order: the
    /// trajectory lies in the convex hull of each segment's five points.
    pub fn position_hulls(&self) -> Vec<[Point; 5]> {
        let mut out = Vec::new();
        for piece in &self.pieces {
            let bern: [_; 2] = std::array::from_fn(|a| {
                Quantity::Position.bernstein(&self.planes[a], piece.step_s)
            });
            for k in 0..piece.segments() {
                out.push(std::array::from_fn(|r| {
                    std::array::from_fn(|a| {
                        let ax = &piece.axes[a];
                        let z = ax.knots[k];
                        let local = [z[0], z[1], z[2], z[3], ax.snap[k]];
                        bern[a][r].iter().zip(&local).map(|(c, v)| c * v).sum()
                    })
                }));
            }
        }
        out
    }
}
