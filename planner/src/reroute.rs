//! The global route the online replanner tracks ([`crate::replan`]), and its rebuild around the
//! movers when the local program cannot keep them.
//!
//! At first the route is the static plan. When the local programs stay infeasible (a brief
//! infeasibility, a person walking into the robot, is braked through along the previous
//! solution), or the progress along the route stalls with a person standing near (in the gap
//! the static plan takes: the local program waits in front of them), the route is blocked. It
//! is then rebuilt, at most once per [`REBUILD_EVERY_S`] of simulated time: RRT* ([`crate::rrt::rrt_star`], the scenario's own
//! seed and budget) from the reference's position to the goal through the furniture and every
//! mover's disc where it stands, shortcut, and walked at the planner's speed bound. It is a
//! target for the local program, which keeps the tilt, speed, map and obstacle bounds, not a
//! reference. Like the local program it depends only on the cycle's simulated state, so the
//! run stays bit-reproducible.

use crate::config::{MapBounds, RrtConfig};
use crate::geometry::{ConvexPolygon, Point, distance};
use crate::rrt::{Workspace, rrt_star, shortcut};
use crate::trajectory::Trajectory;

/// The shortest simulated time between two rebuilds \[s\].
pub const REBUILD_EVERY_S: f64 = 1.0;

/// Sides of the polygon that stands for a mover's disc in a rebuild (circumscribed).
const DISC_SIDES: usize = 12;

/// What the replanner tracks: a position for every time of progress.
#[derive(Clone, Debug)]
pub enum Route {
    /// The static plan of the scenario.
    Plan(Trajectory),
    /// A rebuilt route: waypoints walked at constant speed.
    Rebuilt(TimedPath),
}

impl Route {
    /// Its duration \[s\].
    pub fn duration(&self) -> f64 {
        match self {
            Route::Plan(t) => t.duration(),
            Route::Rebuilt(p) => p.duration(),
        }
    }

    /// Its position at progress `s` \[s\], held at both ends.
    pub fn at(&self, s: f64) -> Point {
        match self {
            Route::Plan(t) => {
                let sample = t.sample(s);
                [sample.x, sample.y]
            }
            Route::Rebuilt(p) => p.at(s),
        }
    }
}

/// A polyline walked at constant speed.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedPath {
    points: Vec<Point>,
    /// Arrival time at each point \[s\].
    times: Vec<f64>,
}

impl TimedPath {
    /// `points` (at least one) walked at `speed` \[m/s\].
    pub fn new(points: Vec<Point>, speed: f64) -> Self {
        let mut times = vec![0.0];
        for w in points.windows(2) {
            times.push(times.last().copied().unwrap_or(0.0) + distance(w[0], w[1]) / speed);
        }
        Self { points, times }
    }

    /// Time to walk it \[s\].
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The position at time `s`, held at both ends.
    pub fn at(&self, s: f64) -> Point {
        let i = self.times.partition_point(|&t| t <= s);
        if i == 0 {
            return self.points[0];
        }
        if i == self.points.len() {
            return self.points[i - 1];
        }
        let (a, b) = (self.points[i - 1], self.points[i]);
        let w = (s - self.times[i - 1]) / (self.times[i] - self.times[i - 1]);
        [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
    }
}

/// The settings of a rebuild: where the robot may go, the search, the goal and the speed (the
/// furniture and the clearance are the replanner's own, [`RebuildSpace::rebuild`]'s arguments).
#[derive(Clone, Debug)]
pub struct RebuildSpace {
    /// Where the robot's centre may be (the map minus the footprint radius).
    pub bounds: MapBounds,
    /// RRT*'s seed and budget.
    pub rrt: RrtConfig,
    /// The goal.
    pub goal: Point,
    /// Speed the rebuilt route is walked at \[m/s\].
    pub speed: f64,
}

impl RebuildSpace {
    /// The route from `from` to the goal keeping `clearance` \[m\] from the `furniture` and
    /// from the `people` (discs: centre, radius) where they stand; `None` when RRT* finds
    /// none within its budget. A person closer to `from` than the clearance is taken as a
    /// disc that just reaches the clearance (the local program is keeping the robot off
    /// them): the route leads away.
    pub fn rebuild(
        &self,
        furniture: &[ConvexPolygon],
        clearance: f64,
        people: impl Iterator<Item = (Point, f64)>,
        from: Point,
    ) -> Option<TimedPath> {
        let mut polygons = furniture.to_vec();
        for (centre, radius) in people {
            let radius = radius.min(distance(centre, from) - clearance - 1e-3);
            if radius > 1e-3 {
                polygons.extend(disc_polygon(centre, radius));
            }
        }
        let ws = Workspace { polygons: &polygons, radius: clearance, bounds: self.bounds };
        let found = rrt_star(from, self.goal, &ws, &self.rrt).ok()?;
        Some(TimedPath::new(shortcut(&found.path, &ws), self.speed))
    }
}

/// The regular polygon of [`DISC_SIDES`] sides around the disc of `radius` at `centre`.
fn disc_polygon(centre: Point, radius: f64) -> Option<ConvexPolygon> {
    let step = std::f64::consts::TAU / DISC_SIDES as f64;
    let outer = radius / (step / 2.0).cos();
    let vertices = (0..DISC_SIDES)
        .map(|i| {
            let a = i as f64 * step;
            [centre[0] + outer * a.cos(), centre[1] + outer * a.sin()]
        })
        .collect();
    ConvexPolygon::new(vertices).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timed_path_is_walked_at_its_speed_and_held_at_its_ends() {
        let path = TimedPath::new(vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], 0.5);
        assert_eq!(path.duration(), 14.0);
        assert_eq!(path.at(-1.0), [0.0, 0.0]);
        assert_eq!(path.at(2.0), [1.0, 0.0]);
        assert_eq!(path.at(8.0), [3.0, 1.0]);
        assert_eq!(path.at(20.0), [3.0, 4.0]);
    }

    #[test]
    fn a_rebuilt_route_goes_round_a_person_standing_in_the_way() {
        let space = RebuildSpace {
            bounds: MapBounds { x_min: -0.8, x_max: 6.8, y_min: -2.8, y_max: 2.8 },
            rrt: RrtConfig { seed: 7, max_iterations: 3000, ..RrtConfig::default() },
            goal: [6.0, 0.0],
            speed: 0.3,
        };
        let standing = std::iter::once(([3.0, 0.0], 0.25));
        let route = space.rebuild(&[], 0.26, standing, [0.0, 0.0]).expect("a way round");
        let steps = (route.duration() / 0.01) as usize;
        let nearest = (0..=steps)
            .map(|i| distance(route.at(i as f64 * 0.01), [3.0, 0.0]))
            .fold(f64::INFINITY, f64::min);
        assert!(nearest >= 0.25 + 0.26 - 1e-6, "passes the person at {nearest} m");
        assert_eq!(route.at(route.duration()), [6.0, 0.0]);
    }
}
