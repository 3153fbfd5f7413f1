//! Moving obstacles (`[[planner.movers]]`): discs, e.g. people walking through the room, whose
//! centre is a function of the simulated time only, so every process that needs a mover's
//! position (the planner stage's half-planes, the metrics' clearance, the recorder's
//! `/obstacles` channel) computes the same one.
//!
//! A mover moves either along `waypoints = [[t, x, y], ...]` (piecewise linear in time, at the
//! first point before its time and held at the last after it) or at a constant `velocity` from
//! `start`, reflected at the map's walls (its disc stays inside the map).

use crate::config::MapBounds;
use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// How a mover moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Motion {
    /// `[t, x, y]` points, times increasing \[s, m, m\].
    Waypoints(Vec<[f64; 3]>),
    /// From `start` at `velocity`, reflected at the walls \[m, m/s\].
    Bouncing {
        /// Position at `t = 0` \[m\].
        start: Point,
        /// Velocity until the first wall \[m/s\].
        velocity: Point,
    },
}

/// One mover as written in `[[planner.movers]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MoverTable", into = "MoverTable")]
pub struct MoverSpec {
    /// Radius of the mover's disc \[m\].
    pub radius: f64,
    /// Its motion.
    pub motion: Motion,
}

/// A mover's table read key by key, so that a mistyped key is refused at its own line; which
/// keys go together is checked after.
#[derive(Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct MoverTable {
    radius: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    waypoints: Option<Vec<[f64; 3]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    start: Option<Point>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    velocity: Option<Point>,
}

impl TryFrom<MoverTable> for MoverSpec {
    type Error = String;

    fn try_from(t: MoverTable) -> Result<Self, String> {
        let motion = match (t.waypoints, t.start, t.velocity) {
            (Some(points), None, None) => Motion::Waypoints(points),
            (None, Some(start), Some(velocity)) => Motion::Bouncing { start, velocity },
            _ => {
                return Err(
                    "a mover takes either `waypoints` or both `start` and `velocity`".to_owned()
                );
            }
        };
        Ok(Self { radius: t.radius, motion })
    }
}

impl From<MoverSpec> for MoverTable {
    fn from(m: MoverSpec) -> Self {
        let (waypoints, start, velocity) = match m.motion {
            Motion::Waypoints(points) => (Some(points), None, None),
            Motion::Bouncing { start, velocity } => (None, Some(start), Some(velocity)),
        };
        Self { radius: m.radius, waypoints, start, velocity }
    }
}

/// A mover at one instant: its disc's centre and velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoverState {
    /// Centre \[m\].
    pub centre: Point,
    /// Velocity \[m/s\].
    pub velocity: Point,
}

impl MoverSpec {
    /// What is wrong with the mover in the map `map`, if anything.
    pub fn check(&self, map: &MapBounds) -> Result<(), String> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(format!("radius = {} must be finite and > 0", self.radius));
        }
        match &self.motion {
            Motion::Waypoints(points) => {
                if points.is_empty() {
                    return Err("waypoints is empty".to_owned());
                }
                if let Some(p) = points.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
                    return Err(format!("waypoint {p:?} is not finite"));
                }
                if let Some(w) = points.windows(2).find(|w| w[1][0] <= w[0][0]) {
                    return Err(format!(
                        "waypoint times must increase: {} then {}",
                        w[0][0], w[1][0]
                    ));
                }
            }
            Motion::Bouncing { start, velocity } => {
                if !start.iter().chain(velocity).all(|v| v.is_finite()) {
                    return Err(format!("start {start:?} or velocity {velocity:?} is not finite"));
                }
                let [x, y] = walls(map, self.radius);
                if x.0 >= x.1 || y.0 >= y.1 {
                    return Err(format!(
                        "a disc of radius {} does not fit in the map",
                        self.radius
                    ));
                }
                let inside = (x.0..=x.1).contains(&start[0]) && (y.0..=y.1).contains(&start[1]);
                if !inside {
                    return Err(format!("start {start:?} puts the disc outside the map ({map})"));
                }
            }
        }
        Ok(())
    }

    /// The mover at time `t` \[s\] in the map `map` (whose walls reflect a bouncing mover).
    pub fn at(&self, t: f64, map: &MapBounds) -> MoverState {
        match &self.motion {
            Motion::Waypoints(points) => along(points, t),
            Motion::Bouncing { start, velocity } => {
                let [x, y] = walls(map, self.radius);
                let (cx, vx) = reflected(start[0], velocity[0], t, x);
                let (cy, vy) = reflected(start[1], velocity[1], t, y);
                MoverState { centre: [cx, cy], velocity: [vx, vy] }
            }
        }
    }

    /// The prediction `tau` seconds after the state `now` of this mover: at `now`'s velocity,
    /// reflected at the map's walls as a bouncing mover is (a person walks round, not through,
    /// a wall). Exact for a bouncing mover; for one on waypoints it misses the turns.
    pub fn predicted(&self, now: &MoverState, tau: f64, map: &MapBounds) -> MoverState {
        let axis = |i: usize, range: (f64, f64)| {
            let (c, v) = (now.centre[i], now.velocity[i]);
            // A waypoint mover may stand outside the walls: it goes straight on there.
            if (range.0..=range.1).contains(&c) {
                reflected(c, v, tau, range)
            } else {
                (c + v * tau, v)
            }
        };
        let [x, y] = walls(map, self.radius);
        let ((cx, vx), (cy, vy)) = (axis(0, x), axis(1, y));
        MoverState { centre: [cx, cy], velocity: [vx, vy] }
    }
}

/// The range of a disc's centre of radius `r` in the map, per axis.
fn walls(map: &MapBounds, r: f64) -> [(f64, f64); 2] {
    [(map.x_min + r, map.x_max - r), (map.y_min + r, map.y_max - r)]
}

/// Position and velocity along piecewise linear `[t, x, y]` points (held before the first and
/// after the last).
fn along(points: &[[f64; 3]], t: f64) -> MoverState {
    let hold = |p: &[f64; 3]| MoverState { centre: [p[1], p[2]], velocity: [0.0; 2] };
    let next = points.partition_point(|p| p[0] <= t);
    match (next.checked_sub(1).map(|i| &points[i]), points.get(next)) {
        (Some(a), Some(b)) => {
            let s = (t - a[0]) / (b[0] - a[0]);
            let velocity = [(b[1] - a[1]) / (b[0] - a[0]), (b[2] - a[2]) / (b[0] - a[0])];
            MoverState { centre: [a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])], velocity }
        }
        (Some(last), None) => hold(last),
        (None, first) => hold(first.expect("a checked mover has a waypoint")),
    }
}

/// One axis of a bouncing mover: from `x0` at `v`, reflected at the ends of `[lo, hi]`.
fn reflected(x0: f64, v: f64, t: f64, (lo, hi): (f64, f64)) -> (f64, f64) {
    let span = hi - lo;
    let unfolded = (x0 - lo + v * t).rem_euclid(2.0 * span);
    if unfolded <= span { (lo + unfolded, v) } else { (lo + 2.0 * span - unfolded, -v) }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: MapBounds = MapBounds { x_min: 0.0, x_max: 4.0, y_min: 0.0, y_max: 2.0 };

    #[test]
    fn waypoints_are_linear_in_time_and_held_at_both_ends() {
        let m = MoverSpec {
            radius: 0.3,
            motion: Motion::Waypoints(vec![[1.0, 0.0, 0.0], [3.0, 2.0, -1.0], [4.0, 2.0, 0.0]]),
        };
        assert_eq!(m.at(0.0, &MAP), MoverState { centre: [0.0, 0.0], velocity: [0.0, 0.0] });
        assert_eq!(m.at(2.0, &MAP), MoverState { centre: [1.0, -0.5], velocity: [1.0, -0.5] });
        assert_eq!(m.at(3.5, &MAP).centre, [2.0, -0.5]);
        assert_eq!(m.at(9.0, &MAP), MoverState { centre: [2.0, 0.0], velocity: [0.0, 0.0] });
        // The velocity is the position's derivative between the points.
        let (a, b) = (m.at(1.5, &MAP).centre, m.at(1.5 + 1e-6, &MAP).centre);
        assert!(((b[0] - a[0]) / 1e-6 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_bouncing_mover_reflects_at_the_walls_and_keeps_its_disc_inside() {
        let m = MoverSpec {
            radius: 0.5,
            motion: Motion::Bouncing { start: [1.0, 1.0], velocity: [1.0, 0.25] },
        };
        m.check(&MAP).unwrap();
        // x in [0.5, 3.5]: reaches 3.5 at t = 2.5, back at 1.0 at t = 5, at 0.5 at t = 5.5.
        let s = m.at(3.0, &MAP);
        assert!((s.centre[0] - 3.0).abs() < 1e-12 && s.velocity[0] == -1.0, "{s:?}");
        assert!((m.at(5.5, &MAP).centre[0] - 0.5).abs() < 1e-12);
        assert_eq!(m.at(6.0, &MAP).velocity[0], 1.0);
        for k in 0..2000 {
            let c = m.at(k as f64 * 0.01, &MAP).centre;
            assert!((0.5..=3.5).contains(&c[0]) && (0.5..=1.5).contains(&c[1]), "{c:?}");
        }
    }

    #[test]
    fn a_prediction_goes_on_at_the_velocity_and_turns_at_the_walls_like_the_mover() {
        let m = MoverSpec {
            radius: 0.5,
            motion: Motion::Bouncing { start: [1.0, 1.0], velocity: [1.0, 0.25] },
        };
        // From its state at 1 s, 2 s on: the wall at x = 3.5 turned it at 2.5 s.
        let now = m.at(1.0, &MAP);
        assert_eq!(m.predicted(&now, 2.0, &MAP), m.at(3.0, &MAP));
        // A waypoint mover outside the walls goes straight on.
        let outside = MoverState { centre: [-1.0, 1.0], velocity: [-1.0, 0.0] };
        let ahead = m.predicted(&outside, 1.0, &MAP);
        assert_eq!((ahead.centre[0], ahead.velocity[0]), (-2.0, -1.0));
    }

    #[test]
    fn bad_movers_are_refused_with_the_reason() {
        let bad = |radius, motion| MoverSpec { radius, motion }.check(&MAP).unwrap_err();
        let still = Motion::Waypoints(vec![[0.0, 1.0, 1.0]]);
        assert!(bad(0.0, still.clone()).contains("radius"));
        assert!(bad(0.3, Motion::Waypoints(vec![])).contains("empty"));
        let back = Motion::Waypoints(vec![[1.0, 0.0, 0.0], [1.0, 1.0, 1.0]]);
        assert!(bad(0.3, back).contains("increase"));
        let out = Motion::Bouncing { start: [3.9, 1.0], velocity: [0.0, 0.0] };
        assert!(bad(0.3, out).contains("outside the map"));
        let big = Motion::Bouncing { start: [2.0, 1.0], velocity: [0.0, 0.0] };
        assert!(bad(1.5, big).contains("does not fit"));
    }
}
