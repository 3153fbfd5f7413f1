//! The two ways around the obstacles that block the straight move (scenario 2).
//!
//! The shortest path from start to goal around one convex obstacle on a given side is the
//! boundary of the convex hull of start, goal and the obstacle on that side. With several
//! blocking obstacles this planner takes the hull of all of them together, so the candidates are
//! "all on the left" and "all on the right" of the line from start to goal; a candidate that
//! touches any obstacle is dropped (such maps call for RRT*). Obstacles are inflated by the
//! footprint radius plus [`CLEARANCE`] so the candidate polylines are strictly collision-free
//! references for the corridor refinement ([`crate::corridor`]).

use crate::geometry::{ConvexPolygon, Point, convex_hull};
use serde::Serialize;

/// Extra margin of the candidate polylines beyond the footprint radius \[m\].
pub const CLEARANCE: f64 = 0.02;

/// Which way round the blocking obstacles a candidate goes, seen from start towards goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Nothing blocks the straight line.
    Straight,
    /// Obstacles on the right, path on the left.
    Left,
    /// Obstacles on the left, path on the right.
    Right,
}

/// A candidate reference path.
#[derive(Clone, Debug, PartialEq)]
pub struct SidePath {
    /// Which side.
    pub side: Side,
    /// Polyline from start to goal.
    pub path: Vec<Point>,
}

fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn clear(path: &[Point], polygons: &[ConvexPolygon], radius: f64) -> bool {
    path.windows(2).all(|w| polygons.iter().all(|p| !p.within(w, radius)))
}

/// Candidate polylines from `start` to `goal` around `polygons` (not inflated) for a robot of
/// footprint `radius`: the straight line if nothing blocks it, else the collision-free ones of
/// the left and right hull chains.
pub fn side_paths(
    start: Point,
    goal: Point,
    polygons: &[ConvexPolygon],
    radius: f64,
) -> Vec<SidePath> {
    let blocking: Vec<&ConvexPolygon> =
        polygons.iter().filter(|p| p.segment_distance(start, goal) < radius + CLEARANCE).collect();
    if blocking.is_empty() {
        return vec![SidePath { side: Side::Straight, path: vec![start, goal] }];
    }
    let mut points = vec![start, goal];
    for p in &blocking {
        points.extend_from_slice(p.offset(radius + CLEARANCE).vertices());
    }
    let hull = convex_hull(&points);
    let (Some(s), Some(g)) =
        (hull.iter().position(|&p| p == start), hull.iter().position(|&p| p == goal))
    else {
        // Start or goal inside the hull of the blocking obstacles: no simple side exists.
        return Vec::new();
    };
    let n = hull.len();
    // Counter-clockwise from start to goal, and clockwise from start to goal.
    let ccw: Vec<Point> = (0..n).map(|i| hull[(s + i) % n]).take((g + n - s) % n + 1).collect();
    let cw: Vec<Point> = (0..n).map(|i| hull[(s + n - i) % n]).take((s + n - g) % n + 1).collect();
    [ccw, cw]
        .into_iter()
        .map(|path| {
            let left = path.iter().any(|&p| cross(start, goal, p) > 0.0);
            SidePath { side: if left { Side::Left } else { Side::Right }, path }
        })
        .filter(|c| clear(&c.path, polygons, radius))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_2_has_a_left_and_a_right_way() {
        let rect = ConvexPolygon::rectangle([2.0, 2.5], [4.0, 1.0], 0.0).unwrap();
        let c = side_paths([0.0, 0.0], [5.0, 5.0], &[rect], 0.2);
        assert_eq!(c.len(), 2);
        let sides: Vec<Side> = c.iter().map(|c| c.side).collect();
        assert!(sides.contains(&Side::Left) && sides.contains(&Side::Right));
        for cand in &c {
            assert_eq!((cand.path[0], *cand.path.last().unwrap()), ([0.0, 0.0], [5.0, 5.0]));
            // Left goes round the end at x = 0, right round the end at x = 4.
            let xs: Vec<f64> = cand.path.iter().map(|p| p[0]).collect();
            match cand.side {
                Side::Left => assert!(xs.iter().any(|&x| x < 0.0)),
                _ => assert!(xs.iter().any(|&x| x > 4.2)),
            }
        }
    }

    #[test]
    fn unblocked_move_is_straight() {
        let rect = ConvexPolygon::rectangle([4.0, 0.0], [1.0, 1.0], 0.0).unwrap();
        let c = side_paths([0.0, 0.0], [0.0, 5.0], &[rect], 0.2);
        assert_eq!(c, vec![SidePath { side: Side::Straight, path: vec![[0.0, 0.0], [0.0, 5.0]] }]);
    }
}
