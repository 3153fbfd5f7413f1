//! Algorithm 2: one time-optimal flat trajectory per waypoint segment, chained.
//!
//! Following the paper, segment `i` (from waypoint `i` to `i + 1`, length `l_i`) gets
//! `N_i = N l_i / max l` samples (at least [`MIN_SEGMENTS`]) and boundary velocities along the
//! path: it starts with `v_w(i)` and ends with `v_w(i + 1)`, where `v_w(i)` points along segment
//! `i` with the configured waypoint speed (`(w_{i+1} - w_i) / (l_i k)` with `1 / k` that speed),
//! and the first and last waypoints are at rest. Tilt and tilt rate are zero at every waypoint.
//! Each segment is Algorithm 1 with those boundary states. Beyond the paper, each segment also
//! keeps its straight line's separating half-planes from nearby obstacles
//! ([`crate::corridor`]), so the chained reference is collision-free as well. They are imposed
//! lazily ([`HalfPlanes::Lazy`]): a segment's minimum-time trajectory usually keeps clear of
//! them anyway, and then the cheaper problem without them gives the same certified result.

use crate::corridor::{halfplanes, polyline_windows};
use crate::geometry::{Point, distance};
use crate::lp::SegmentHalfPlane;
use crate::plan::{Context, PlanError, boundary};
use crate::search::{Certificate, HalfPlanes, Proof, min_time};
use crate::trajectory::{Piece, Trajectory};

/// Fewest samples a waypoint segment gets.
pub const MIN_SEGMENTS: usize = 16;

/// Algorithm 2's chained reference and the certificate of each segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Algorithm2 {
    /// The chained reference (one piece per waypoint segment).
    pub trajectory: Trajectory,
    /// Arrival time \[s\].
    pub duration_s: f64,
    /// Each segment's optimality certificate, in order.
    pub segments: Vec<Certificate>,
}

/// Velocity at each waypoint: rest at the ends, `speed` along the outgoing segment inside.
pub fn waypoint_velocities(waypoints: &[Point], speed: f64) -> Vec<Point> {
    let m = waypoints.len();
    (0..m)
        .map(|i| {
            if i == 0 || i + 1 == m {
                return [0.0, 0.0];
            }
            let (a, b) = (waypoints[i], waypoints[i + 1]);
            let l = distance(a, b);
            [speed * (b[0] - a[0]) / l, speed * (b[1] - a[1]) / l]
        })
        .collect()
}

/// Half-planes keeping a straight segment's grid on the free side of nearby obstacles: the
/// corridor's, seeded by the straight line.
fn straight_halfplanes(
    ctx: &Context,
    a: Point,
    b: Point,
    segments: usize,
) -> Vec<SegmentHalfPlane> {
    let windows = polyline_windows(&[a, b], segments);
    halfplanes(&windows, &ctx.polygons, ctx.config.obstacle_clearance()).0
}

/// Algorithm 2 through `waypoints` (collision-free polyline from start to goal).
pub(crate) fn algorithm2(ctx: &Context, waypoints: &[Point]) -> Result<Algorithm2, PlanError> {
    let cfg = ctx.config;
    let velocities = waypoint_velocities(waypoints, cfg.rrt.waypoint_speed);
    let lengths: Vec<f64> = waypoints.windows(2).map(|w| distance(w[0], w[1])).collect();
    let longest = lengths.iter().copied().fold(0.0, f64::max);
    let mut pieces = Vec::new();
    let mut certificates = Vec::new();
    let mut t0 = 0.0;
    for (i, l) in lengths.iter().enumerate() {
        let (a, b) = (waypoints[i], waypoints[i + 1]);
        let start = boundary(a, velocities[i]);
        let end = boundary(b, velocities[i + 1]);
        let mut n = ((cfg.samples as f64 * l / longest).round() as usize).max(MIN_SEGMENTS);
        // The search's own estimate accounts for the boundary velocities.
        let mut guess = 0.0;
        // Algorithm 1 on this segment: refine the grid until the step meets the sample time.
        let found = loop {
            let mut problem = ctx.problem(n, start, end);
            problem.halfplanes = straight_halfplanes(ctx, a, b, n);
            let found =
                min_time(&problem, guess, cfg.tolerance, HalfPlanes::Lazy, Proof::Certified)?;
            if found.horizon / n as f64 <= cfg.sample_time {
                break found;
            }
            n = (found.horizon / cfg.sample_time).ceil() as usize;
            guess = found.horizon;
        };
        certificates.push(found.proof().clone());
        pieces.push(Piece { start_s: t0, step_s: found.step_s, axes: found.axes });
        t0 += found.horizon;
    }
    Ok(Algorithm2 {
        trajectory: Trajectory::new(ctx.planes, pieces),
        duration_s: t0,
        segments: certificates,
    })
}
