//! The planner's side of the obstacle barrier (`[safety] filter = "tilt+obstacles"`): per step,
//! the nearest obstacles as half-planes on the reference's flat output, carried by the
//! reference sample so that a controller process needs no map (see
//! `controller::ecbf::obstacle`).
//!
//! For the reference's flat output `p` (Eq. 87 scaled to metres, `p = pos + l_F theta`) and a
//! convex obstacle with closest point `b`, the line through `b` normal to `n = (b - p) / |b - p|`
//! supports the obstacle (it lies in `n . z >= n . b`), so every point with
//! `n . z <= n . b - r` keeps its disc of radius `r` (the footprint) off the obstacle. The
//! [`OBSTACLE_ROWS`] nearest obstacles give one half-plane each, nearest first (ties by file
//! order). Static obstacles: the offsets' rates are 0.
//!
//! A mover (`[[planner.movers]]`, a disc of radius `R` at `c(t)` moving at `v(t)`) gives the
//! separating half-plane with `n = (c - p) / |c - p|` through the disc's nearest point
//! `b = c - R n`: `n . z <= n . c - R - r`. Its offset moves at `d' = n . v` (the normal held
//! over the step), the rate term of the barrier's `h'` (`controller::ecbf::obstacle`), so the
//! row brakes for a mover coming at the robot before the offset has reached it; the filter
//! takes a mover's row on the distance to its disc instead (`controller::ecbf::obstacle`).
//!
//! Every row keeps the flat output [`BALL_LEAD`] further off than the footprint: the barrier
//! holds `p_F`, and the ball runs ahead of it by `l_F theta`.

use controller::io::{Disc, HalfPlane, OBSTACLE_ROWS};
use model::Params;
use model::flat::FlatMaps;
use model::planar::Plane;
use planner::config::MapBounds;
use planner::geometry::{ConvexPolygon, distance};
use planner::movers::MoverSpec;

/// How much further than the footprint every row keeps the flat output from the obstacle
/// \[m\]. The ball is at `p_F - l_F theta`: while the body leans back to brake, the ball runs
/// ahead of the flat output the barrier holds, by 5.5 cm at the tilt bound of 0.1 rad
/// (`l_F` = 0.546 m). With the rows moved out by `BALL_LEAD`, the footprint around the ball
/// keeps clear for a lean of up to `BALL_LEAD / l_F` = 0.018 rad away from the obstacle. The
/// planner's tube leaves the room: the reference's flat output keeps at least
/// `tracking_margin - l_F theta_r` = 0.027 m of every untightened row
/// (`cli/tests/obstacle_barrier.rs`), so it keeps the tightened rows too. Measured on the
/// movers sweeps of scenario 3 (`ballbot results --sweeps`): without it, HSMC-ESO grazed the
/// sofa by 6.5 mm on seed 24 (its flat output 2.4 cm off, the ball 3.1 cm ahead); with 1 cm
/// every replanned run keeps clear. 2 cm cleared more there but let the 10 N push of
/// `cli/tests/obstacle_barrier.rs` touch (-1.2 mm; 1 cm: 7.9 mm of clearance left).
pub const BALL_LEAD: f64 = 0.01;

/// The rows of [`NearestObstacles::at`]: half-planes, the movers' discs beside them, how many.
pub type Rows = ([HalfPlane; OBSTACLE_ROWS], [Option<Disc>; OBSTACLE_ROWS], usize);

/// The obstacles of a scenario and what turns a reference into its flat output.
#[derive(Clone, Debug)]
pub struct NearestObstacles {
    polygons: Vec<ConvexPolygon>,
    movers: Vec<MoverSpec>,
    map: MapBounds,
    footprint: f64,
    maps: [FlatMaps; 2],
}

impl NearestObstacles {
    /// The obstacles `polygons` (not inflated) of a robot `params` of footprint radius
    /// `footprint` \[m\].
    pub fn new(params: &Params, polygons: Vec<ConvexPolygon>, footprint: f64) -> Self {
        let maps = [FlatMaps::new(params, Plane::Xz), FlatMaps::new(params, Plane::Yz)];
        Self { polygons, movers: Vec::new(), map: MapBounds::default(), footprint, maps }
    }

    /// The same with the movers `movers` of the map `map` (validated by the caller).
    pub fn with_movers(mut self, movers: Vec<MoverSpec>, map: MapBounds) -> Self {
        self.movers = movers;
        self.map = map;
        self
    }

    /// The flat output `p_F = [p_x, p_y]` of the position `[x, y]` and the tilts `phi_y`
    /// (xz plane) and `phi_x` (yz plane) \[m\].
    pub fn flat_output(&self, pos: [f64; 2], phi_y: f64, phi_x: f64) -> [f64; 2] {
        let [xz, yz] = &self.maps;
        [xz.flat_output(pos[0], phi_y) / xz.s1, yz.flat_output(pos[1], phi_x) / yz.s1]
    }

    /// The half-planes at time `t` \[s\] of the obstacles and movers nearest to the flat
    /// output `p`, nearest first (ties: obstacles in file order, then movers), each mover's
    /// disc beside its row, and how many are set (an obstacle `p` touches gives none; a mover
    /// gives one unless `p` is at its centre, since the robot, not the reference, must keep
    /// out of it: the filter takes the row again at the robot, `Reference::obstacles_at`).
    pub fn at(&self, p: [f64; 2], t: f64) -> Rows {
        let obstacles = self.polygons.iter().map(|poly| {
            let b = poly.closest_point(p);
            let d = distance(b, p);
            // The disc of radius 0 at b: its separating half-plane is the supporting line.
            let row = HalfPlane::separating(&Disc { centre: b, ..Disc::default() }, p);
            (d, row.map(|r| HalfPlane { offset: r.offset - self.footprint - BALL_LEAD, ..r }), None)
        });
        let movers = self.movers.iter().map(|m| {
            let s = m.at(t, &self.map);
            let disc = Disc {
                centre: s.centre,
                radius: m.radius + self.footprint + BALL_LEAD,
                velocity: s.velocity,
            };
            (distance(s.centre, p) - m.radius, HalfPlane::separating(&disc, p), Some(disc))
        });
        let mut near: Vec<(f64, usize, HalfPlane, Option<Disc>)> = obstacles
            .chain(movers)
            .enumerate()
            .filter_map(|(i, (d, row, disc))| row.map(|row| (d, i, row, disc)))
            .collect();
        near.sort_by(|u, v| u.0.total_cmp(&v.0).then(u.1.cmp(&v.1)));
        let mut rows = [HalfPlane::default(); OBSTACLE_ROWS];
        let mut discs = [None; OBSTACLE_ROWS];
        for ((row, disc), &(_, _, r, d)) in rows.iter_mut().zip(&mut discs).zip(&near) {
            (*row, *disc) = (r, d);
        }
        (rows, discs, near.len().min(OBSTACLE_ROWS))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::movers::Motion;

    /// A room with a square at x in [2, 3] and a person walking towards -y at 0.5 m/s.
    fn room() -> NearestObstacles {
        let square = ConvexPolygon::rectangle([2.5, 0.0], [1.0, 1.0], 0.0).unwrap();
        let walker = MoverSpec {
            radius: 0.3,
            motion: Motion::Waypoints(vec![[0.0, 0.0, 2.0], [4.0, 0.0, 0.0]]),
        };
        NearestObstacles::new(&Params::default(), vec![square], 0.2)
            .with_movers(vec![walker], MapBounds::default())
    }

    #[test]
    fn a_movers_row_separates_its_disc_and_moves_with_it() {
        let (rows, discs, count) = room().at([0.0, 0.0], 2.0);
        assert_eq!(count, 2);
        // The walker at (0, 1), 0.7 m off the disc: nearest, then the square 1.5 m away.
        let walker = rows[0];
        assert_eq!(walker.normal, [0.0, 1.0]);
        assert!((walker.offset - (1.0 - 0.3 - 0.2 - BALL_LEAD)).abs() < 1e-12);
        assert!((walker.speed + 0.5).abs() < 1e-12, "coming at the robot: d' = n . v < 0");
        assert_eq!(
            discs[0],
            Some(Disc { centre: [0.0, 1.0], radius: 0.5 + BALL_LEAD, velocity: [0.0, -0.5] })
        );
        assert_eq!((rows[1].normal, rows[1].offset, discs[1]), ([1.0, 0.0], 1.8 - BALL_LEAD, None));
    }

    #[test]
    fn the_filter_takes_a_movers_row_again_at_the_robot_not_at_the_reference() {
        // The reference runs through the walker (at its centre side, (0, 1.2)); the robot stays
        // at the origin: its row must keep it below the walker, whatever side the reference is.
        let (obstacles, discs, count) = room().at([0.0, 1.2], 2.0);
        assert_eq!(obstacles[0].normal, [0.0, -1.0], "from the reference the disc is below");
        let reference = controller::Reference {
            obstacles,
            obstacle_count: count,
            discs,
            ..controller::Reference::default()
        };
        let (rows, n) = reference.obstacles_at([0.0, 0.0]);
        assert_eq!(n, count);
        assert_eq!(rows[0].normal, [0.0, 1.0]);
        assert!(
            (rows[0].margin([0.0, 0.0]) - (0.5 - BALL_LEAD)).abs() < 1e-12,
            "0.5 m less the lead"
        );
        assert_eq!(rows[1], obstacles[1], "a static row is kept as it came");
    }
}
