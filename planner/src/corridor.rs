//! Obstacles as separating half-planes per segment, refined until the arrival time settles.
//!
//! Staying outside an obstacle is not convex, so each segment `k` of the grid gets, for every
//! obstacle near it, one half-plane that the whole segment must satisfy (on its Bernstein
//! coefficients, [`crate::lp::SegmentHalfPlane`]). The half-plane separates a reference set of
//! points for that segment from the obstacle: the line through their closest points, moved out
//! by the footprint radius. The first reference is a collision-free polyline (the side of an
//! obstacle, or RRT* waypoints) timed by its speed-limited length; later references are the
//! previous solution's own Bernstein coefficients. A separating line of a segment's hull keeps
//! that hull feasible, so each iteration's program contains the previous solution and the
//! arrival time never increases (the convex feasible set algorithm of Liu et al.). The loop stops
//! when an iteration gains less than the tolerance on the final grid, or less than
//! [`COARSE_STOP_GAIN`] times it on the coarse grid, whose rounds only seed the final one.
//!
//! Only obstacles within [`ACTIVE_DISTANCE`] of a segment's reference get a half-plane. After each
//! solve every segment is checked against every obstacle; a segment that came too close to an
//! obstacle without a half-plane gets one and the program is solved again.

use crate::geometry::{ConvexPolygon, Point, separating_halfplane};
use crate::lp::Problem;
use crate::lp::SegmentHalfPlane;
use crate::plan::{Context, PlanError};
use crate::search::{Found, HalfPlanes, Proof, min_time};
use crate::trajectory::Trajectory;
use std::collections::HashSet;

/// Obstacles farther than this (beyond the footprint radius) from a segment's reference get no
/// half-plane for that segment \[m\].
pub const ACTIVE_DISTANCE: f64 = 0.3;

/// Refinement iterations at most on the coarse grid, and grid changes at most on the fine one.
pub const MAX_ITERATIONS: usize = 12;

/// The outcome of the refinement: the last (fastest) certified solution and how it was reached.
#[derive(Clone, Debug, PartialEq)]
pub struct CorridorSolution {
    /// The certified minimum-time solution in the final corridor.
    pub found: Found,
    /// Arrival time after each iteration \[s\] (non-increasing).
    pub history_s: Vec<f64>,
    /// Half-planes of the final program.
    pub halfplanes: usize,
}

/// Per segment, the points of `path` that the segment covers when the polyline is timed by its
/// speed-limited length (each piece takes `max(|dx|, |dy|) / v_max`).
pub fn polyline_windows(path: &[Point], segments: usize) -> Vec<Vec<Point>> {
    let times: Vec<f64> = std::iter::once(0.0)
        .chain(path.windows(2).scan(0.0, |acc, w| {
            *acc += (w[1][0] - w[0][0]).abs().max((w[1][1] - w[0][1]).abs()).max(1e-12);
            Some(*acc)
        }))
        .collect();
    let total = *times.last().expect("a path has points");
    let at = |tau: f64| -> Point {
        let i = times.partition_point(|&t| t <= tau).clamp(1, path.len() - 1);
        let (t0, t1) = (times[i - 1], times[i]);
        let s = ((tau - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (a, b) = (path[i - 1], path[i]);
        [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
    };
    (0..segments)
        .map(|k| {
            let (t0, t1) =
                (total * k as f64 / segments as f64, total * (k + 1) as f64 / segments as f64);
            let mut pts = vec![at(t0)];
            pts.extend(
                path.iter().zip(&times).filter(|(_, t)| **t > t0 && **t < t1).map(|(p, _)| *p),
            );
            pts.push(at(t1));
            pts
        })
        .collect()
}

/// Per segment of a new grid of `segments` steps, the Bernstein points of the segments of
/// `trajectory` that cover the same fraction of the horizon.
pub fn trajectory_windows(trajectory: &Trajectory, segments: usize) -> Vec<Vec<Point>> {
    let hulls = trajectory.position_hulls();
    let old = hulls.len();
    (0..segments)
        .map(|k| {
            let first = k * old / segments;
            let last = ((k + 1) * old).div_ceil(segments).clamp(first + 1, old);
            hulls[first..last].iter().flatten().copied().collect()
        })
        .collect()
}

/// The half-plane keeping segment `segment` (reference `window`) `radius` away from `poly`.
fn halfplane(
    window: &[Point],
    poly: &ConvexPolygon,
    radius: f64,
    segment: usize,
) -> SegmentHalfPlane {
    let (normal, support) = separating_halfplane(window, poly).unwrap_or_else(|| {
        // The reference's hull touches the obstacle (a polyline cutting a corner inside one
        // window): separate its point farthest from the obstacle instead.
        let far = window
            .iter()
            .copied()
            .max_by(|a, b| poly.distance(*a).total_cmp(&poly.distance(*b)))
            .expect("a window has points");
        separating_halfplane(&[far], poly).expect("reference points are outside obstacles")
    });
    SegmentHalfPlane { segment, normal, offset: support + radius }
}

/// Half-planes for every (segment, obstacle) pair whose reference is within reach, and those
/// pairs.
pub(crate) fn halfplanes(
    windows: &[Vec<Point>],
    polygons: &[ConvexPolygon],
    radius: f64,
) -> (Vec<SegmentHalfPlane>, HashSet<(usize, usize)>) {
    let mut out = Vec::new();
    let mut pairs = HashSet::new();
    for (k, w) in windows.iter().enumerate() {
        for (j, poly) in polygons.iter().enumerate() {
            if poly.within(w, radius + ACTIVE_DISTANCE) {
                out.push(halfplane(w, poly, radius, k));
                pairs.insert((k, j));
            }
        }
    }
    (out, pairs)
}

/// Pairs (segment, obstacle) without a half-plane whose segment hull comes within `radius`.
fn unguarded_collisions(
    trajectory: &Trajectory,
    polygons: &[ConvexPolygon],
    radius: f64,
    guarded: &HashSet<(usize, usize)>,
) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (k, hull) in trajectory.position_hulls().iter().enumerate() {
        for (j, poly) in polygons.iter().enumerate() {
            if !guarded.contains(&(k, j)) && poly.within(hull, radius) {
                out.push((k, j));
            }
        }
    }
    out
}

/// Minimum-time rest-to-rest trajectory from the path's first to its last point through the
/// corridor of obstacle half-planes seeded by `path` (collision-free, at least the footprint
/// radius from every obstacle), refined as described in the module documentation.
///
/// The refinement runs first on a coarse grid of `ceil(N / COARSE_DIVISOR)` segments (at least
/// [`MIN_COARSE`]), then [`FINE_ITERATIONS`] time(s) on the final grid: at least `N` segments
/// and at least the sample time's worth, rounded up to a multiple of the coarse grid (and
/// raised by Algorithm 1 if the step still exceeds the sample time). A uniform quartic spline
/// on the coarse grid is then also one on the fine grid, and the fine half-planes come from its
/// segments' hulls, so the coarse solution is feasible on the fine grid and the arrival time
/// still never increases.
pub(crate) fn corridor_plan(ctx: &Context, path: &[Point]) -> Result<CorridorSolution, PlanError> {
    let cfg = ctx.config;
    let start = crate::plan::boundary(path[0], [0.0, 0.0]);
    let end = crate::plan::boundary(*path.last().expect("a path has points"), [0.0, 0.0]);
    let mut history = Vec::new();
    let coarse = cfg.samples.div_ceil(COARSE_DIVISOR).max(MIN_COARSE).min(cfg.samples);
    let mut state = Refinement { ctx, start, end, guess: ctx.guess(path), history: &mut history };
    let (_, trajectory, _) =
        state.refine(coarse, polyline_windows(path, coarse), MAX_ITERATIONS, Proof::Skipped)?;
    // A multiple of the coarse grid, so that the coarse solution lies in the fine program.
    let at_least = cfg.samples.max((state.guess / cfg.sample_time).ceil() as usize);
    let mut segments = at_least.div_ceil(coarse) * coarse;
    let mut windows = trajectory_windows(&trajectory, segments);
    let mut fine = None;
    for _ in 0..MAX_ITERATIONS {
        let (found, trajectory, problem) =
            state.refine(segments, windows, FINE_ITERATIONS, Proof::Certified)?;
        // Algorithm 1: a step longer than the sample time needs a finer grid.
        if found.horizon / segments as f64 > cfg.sample_time {
            segments = (found.horizon / cfg.sample_time).ceil() as usize;
            windows = trajectory_windows(&trajectory, segments);
            continue;
        }
        fine = Some((found, problem));
        break;
    }
    let (found, problem) = fine.ok_or(PlanError::GridNotSettled { iterations: MAX_ITERATIONS })?;
    Ok(CorridorSolution { found, history_s: history, halfplanes: problem.halfplanes.len() })
}

/// The coarse rounds stop once one gains less than this many times the tolerance: on scenarios
/// 2 and 3 the round after such a gain gained nothing (below `1e-6` relative), and the final
/// grid's round refines the corridor again anyway.
pub const COARSE_STOP_GAIN: f64 = 10.0;

/// The coarse grid has `ceil(N / COARSE_DIVISOR)` segments. The refinement is a local method
/// and the coarse grid steers which corridor it settles in. Measured against `N / 4` (125
/// segments for N = 500, against 100 now): scenario 3 arrives 0.015 % later (22.749 s against
/// 22.746 s), scenario 2 0.045 % sooner (25.074 s against 25.085 s), and scenario 3 plans
/// about 15 % faster.
pub const COARSE_DIVISOR: usize = 5;

/// Fewest segments of the coarse refinement grid.
pub const MIN_COARSE: usize = 32;

/// Refinement iterations on the final grid at most.
pub const FINE_ITERATIONS: usize = 1;

/// State shared by the coarse and fine refinement.
struct Refinement<'a, 'c> {
    ctx: &'a Context<'c>,
    start: [crate::lp::AxisBoundary; 2],
    end: [crate::lp::AxisBoundary; 2],
    guess: f64,
    history: &'a mut Vec<f64>,
}

impl Refinement<'_, '_> {
    /// Up to `iterations` refinements on `segments` steps from the reference `windows`, until
    /// one gains less than the tolerance (on the coarse grid [`COARSE_STOP_GAIN`] times it; on
    /// the final grid, also when its step exceeds the sample time); returns the fastest
    /// solution, its trajectory and its program. The coarse rounds only seed the next ones and
    /// skip the certificate ([`Proof::Skipped`]); the final grid's rounds are certified.
    fn refine(
        &mut self,
        segments: usize,
        mut windows: Vec<Vec<Point>>,
        iterations: usize,
        proof: Proof,
    ) -> Result<(Found, Trajectory, Problem), PlanError> {
        let stop_on_step = proof == Proof::Certified;
        let cfg = self.ctx.config;
        let (radius, tol) = (cfg.obstacle_clearance(), cfg.tolerance);
        let polygons = &self.ctx.polygons;
        let mut best: Option<(Found, Trajectory, Problem)> = None;
        for _ in 0..iterations {
            let (mut hps, mut guarded) = halfplanes(&windows, polygons, radius);
            let (found, trajectory, problem) = loop {
                let mut problem = self.ctx.problem(segments, self.start, self.end);
                problem.halfplanes.clone_from(&hps);
                let found = min_time(&problem, self.guess, tol, HalfPlanes::Imposed, proof)?;
                let trajectory = self.ctx.trajectory(&found);
                let missing = unguarded_collisions(&trajectory, polygons, radius, &guarded);
                if missing.is_empty() {
                    break (found, trajectory, problem);
                }
                for (k, j) in missing {
                    hps.push(halfplane(&windows[k], &polygons[j], radius, k));
                    guarded.insert((k, j));
                }
            };
            self.guess = found.horizon;
            self.history.push(found.horizon);
            windows = trajectory_windows(&trajectory, segments);
            let gain = best.as_ref().map(|(b, ..)| b.horizon - found.horizon);
            let too_coarse = stop_on_step && found.horizon / segments as f64 > cfg.sample_time;
            if best.as_ref().is_none_or(|(b, ..)| found.horizon <= b.horizon) {
                best = Some((found, trajectory, problem));
            }
            let enough = match proof {
                Proof::Certified => tol,
                Proof::Skipped => COARSE_STOP_GAIN * tol,
            };
            if too_coarse || gain.is_some_and(|g| g <= enough * self.guess) {
                break;
            }
        }
        Ok(best.expect("at least one iteration"))
    }
}
