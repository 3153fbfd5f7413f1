//! The scenario's map as the trajectory figures draw it (Figures 5, 11 and 15): room, obstacles
//! as written and as inflated by the footprint radius, RRT* tree and waypoints.

use planner::geometry::{Point, convex_hull};
use planner::{ConfigError, MapBounds, Plan, PlannerConfig};

/// Points per quarter turn on the rounded corners of an inflated obstacle.
const ARC_POINTS: usize = 8;

/// What the trajectory figure draws besides the paths.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapDrawing {
    /// The room; `None` without a planner (balancing in place).
    pub bounds: Option<MapBounds>,
    /// Obstacles as written in the scenario (counter-clockwise vertices).
    pub obstacles: Vec<Vec<Point>>,
    /// The same inflated by the footprint radius: the set the robot's centre must avoid
    /// (Minkowski sum with a disc, corners rounded).
    pub inflated: Vec<Vec<Point>>,
    /// RRT* tree edges.
    pub tree_edges: Vec<[Point; 2]>,
    /// Waypoints the reference passes (RRT mode).
    pub waypoints: Vec<Point>,
    /// Start and goal of the move.
    pub start_goal: Option<[Point; 2]>,
}

impl MapDrawing {
    /// The map of a planner configuration and its plan (tree and waypoints, if any).
    pub fn new(config: &PlannerConfig, plan: Option<&Plan>) -> Result<Self, ConfigError> {
        let polygons = config.polygons()?;
        let inflated =
            polygons.iter().map(|p| inflate(p.vertices(), config.footprint_radius)).collect();
        let tree_edges = plan
            .and_then(|p| p.tree.as_ref())
            .map(|tree| {
                tree.parents
                    .iter()
                    .enumerate()
                    .filter_map(|(i, parent)| parent.map(|p| [tree.nodes[p], tree.nodes[i]]))
                    .collect()
            })
            .unwrap_or_default();
        Ok(Self {
            bounds: Some(config.map),
            obstacles: polygons.iter().map(|p| p.vertices().to_vec()).collect(),
            inflated,
            tree_edges,
            waypoints: plan.and_then(|p| p.waypoints.clone()).unwrap_or_default(),
            start_goal: Some([config.start, config.goal]),
        })
    }
}

/// The convex polygon `vertices` grown by `radius`: the hull of discs of that radius around its
/// vertices (exactly the Minkowski sum with a disc, up to the arc discretisation).
pub fn inflate(vertices: &[Point], radius: f64) -> Vec<Point> {
    if radius <= 0.0 {
        return vertices.to_vec();
    }
    let n = 4 * ARC_POINTS;
    let ring: Vec<Point> = vertices
        .iter()
        .flat_map(|v| {
            (0..n).map(move |i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                [v[0] + radius * a.cos(), v[1] + radius * a.sin()]
            })
        })
        .collect();
    convex_hull(&ring)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inflated_square_keeps_the_radius_from_the_square() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let grown = inflate(&square, 0.2);
        let poly = planner::geometry::ConvexPolygon::new(square.to_vec()).expect("square");
        for p in &grown {
            let d = poly.distance(*p);
            // Hull vertices lie on the arcs: exactly the radius away.
            assert!((d - 0.2).abs() < 1e-9, "vertex {p:?} at {d}");
        }
        // The extreme extent along the axes is the radius past each edge.
        let x_max = grown.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
        assert!((x_max - 1.2).abs() < 1e-12);
    }
}
