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

use controller::io::{HalfPlane, OBSTACLE_ROWS};
use model::Params;
use model::flat::FlatMaps;
use model::planar::Plane;
use planner::geometry::{ConvexPolygon, distance};

/// The obstacles of a scenario and what turns a reference into its flat output.
#[derive(Clone, Debug)]
pub struct NearestObstacles {
    polygons: Vec<ConvexPolygon>,
    footprint: f64,
    maps: [FlatMaps; 2],
}

impl NearestObstacles {
    /// The obstacles `polygons` (not inflated) of a robot `params` of footprint radius
    /// `footprint` \[m\].
    pub fn new(params: &Params, polygons: Vec<ConvexPolygon>, footprint: f64) -> Self {
        let maps = [FlatMaps::new(params, Plane::Xz), FlatMaps::new(params, Plane::Yz)];
        Self { polygons, footprint, maps }
    }

    /// The flat output `p_F = [p_x, p_y]` of the position `[x, y]` and the tilts `phi_y`
    /// (xz plane) and `phi_x` (yz plane) \[m\].
    pub fn flat_output(&self, pos: [f64; 2], phi_y: f64, phi_x: f64) -> [f64; 2] {
        let [xz, yz] = &self.maps;
        [xz.flat_output(pos[0], phi_y) / xz.s1, yz.flat_output(pos[1], phi_x) / yz.s1]
    }

    /// The half-planes of the obstacles nearest to the flat output `p`, nearest first, and how
    /// many are set (an obstacle `p` touches gives none).
    pub fn at(&self, p: [f64; 2]) -> ([HalfPlane; OBSTACLE_ROWS], usize) {
        let mut near: Vec<(f64, usize, [f64; 2])> = self
            .polygons
            .iter()
            .enumerate()
            .map(|(i, poly)| {
                let b = poly.closest_point(p);
                (distance(b, p), i, b)
            })
            .filter(|(d, _, _)| *d > 0.0)
            .collect();
        near.sort_by(|u, v| u.0.total_cmp(&v.0).then(u.1.cmp(&v.1)));
        let mut rows = [HalfPlane::default(); OBSTACLE_ROWS];
        for (row, &(d, _, b)) in rows.iter_mut().zip(&near) {
            let normal = [(b[0] - p[0]) / d, (b[1] - p[1]) / d];
            let offset = normal[0] * b[0] + normal[1] * b[1] - self.footprint;
            *row = HalfPlane { normal, offset, speed: 0.0 };
        }
        (rows, near.len().min(OBSTACLE_ROWS))
    }
}
