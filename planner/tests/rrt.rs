//! RRT* on a map with a known shortest path, determinism, and shortcutting.

use planner::geometry::ConvexPolygon;
use planner::rrt::{Workspace, path_length, rrt_star, shortcut};
use planner::{MapBounds, RrtConfig};

const RADIUS: f64 = 0.1;

fn rectangle() -> [ConvexPolygon; 1] {
    // x in [2, 3], y in [-1, 1], right across the line from (0, 0) to (5, 0).
    [ConvexPolygon::rectangle([2.5, 0.0], [1.0, 2.0], 0.0).unwrap()]
}

fn workspace(polygons: &[ConvexPolygon]) -> Workspace<'_> {
    Workspace {
        polygons,
        radius: RADIUS,
        bounds: MapBounds { x_min: -1.0, x_max: 6.0, y_min: -3.0, y_max: 3.0 },
    }
}

/// Shortest path from (0, 0) to (5, 0) around the rectangle inflated by a disc of radius r
/// (rounded corners at (2, +-1) and (3, +-1)): by symmetry it is a tangent from the start to the
/// corner circle, an arc, the 1 m top edge, an arc and a tangent to the goal. With d the distance
/// from the start to the corner, the tangent is sqrt(d^2 - r^2) long and meets the circle where
/// the path is inclined atan(1/2) + asin(r/d), which the arc turns back to horizontal.
fn shortest() -> f64 {
    let d = 5f64.sqrt();
    let tangent = (d * d - RADIUS * RADIUS).sqrt();
    let arc = RADIUS * (0.5f64.atan() + (RADIUS / d).asin());
    2.0 * (tangent + arc) + 1.0
}

fn cost(seed: u64, iterations: usize) -> f64 {
    let polys = rectangle();
    let cfg =
        RrtConfig { seed, max_iterations: iterations, step_size: 0.5, ..RrtConfig::default() };
    rrt_star([0.0, 0.0], [5.0, 0.0], &workspace(&polys), &cfg).expect("path found").cost
}

#[test]
fn cost_approaches_the_known_shortest_path_as_iterations_grow() {
    let best = shortest();
    assert!((best - 5.5693).abs() < 1e-3, "{best}");
    for seed in [1, 2] {
        let costs: Vec<f64> = [300, 3000, 10000].iter().map(|&n| cost(seed, n)).collect();
        // No collision-free path is shorter than the shortest one.
        assert!(costs.iter().all(|&c| c >= best - 1e-9), "{costs:?}");
        // The excess shrinks as the budget grows ...
        assert!(costs[1] - best < 0.5 * (costs[0] - best), "seed {seed}: {costs:?}");
        assert!(costs[2] < costs[1], "seed {seed}: {costs:?}");
        // ... to within 1 % at 10 000 samples.
        assert!(costs[2] < 1.01 * best, "seed {seed}: {costs:?} vs {best}");
    }
}

#[test]
fn same_seed_same_tree_and_path_other_seed_other_path() {
    let polys = rectangle();
    let ws = workspace(&polys);
    let run = |seed| {
        let cfg = RrtConfig { seed, max_iterations: 1500, ..RrtConfig::default() };
        rrt_star([0.0, 0.0], [5.0, 0.0], &ws, &cfg).unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a.path, b.path);
    assert_eq!(a.tree, b.tree);
    assert_ne!(a.path, c.path);
}

#[test]
fn tree_and_path_are_collision_free_and_costs_consistent() {
    let polys = rectangle();
    let ws = workspace(&polys);
    let cfg = RrtConfig { seed: 3, max_iterations: 2000, ..RrtConfig::default() };
    let r = rrt_star([0.0, 0.0], [5.0, 0.0], &ws, &cfg).unwrap();
    for (i, parent) in r.tree.parents.iter().enumerate() {
        if let Some(p) = *parent {
            let (a, b) = (r.tree.nodes[p], r.tree.nodes[i]);
            assert!(ws.segment_free(a, b));
            let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!(len <= cfg.step_size + 1e-12);
            assert!((r.tree.costs[i] - r.tree.costs[p] - len).abs() < 1e-9, "cost of node {i}");
        }
    }
    assert!(r.path.windows(2).all(|w| ws.segment_free(w[0], w[1])));
    assert!((r.cost - path_length(&r.path)).abs() < 1e-12);
}

#[test]
fn shortcutting_shortens_and_stays_free() {
    let polys = rectangle();
    let ws = workspace(&polys);
    let cfg = RrtConfig { seed: 5, max_iterations: 400, ..RrtConfig::default() };
    let r = rrt_star([0.0, 0.0], [5.0, 0.0], &ws, &cfg).unwrap();
    let short = shortcut(&r.path, &ws);
    assert!(short.len() <= r.path.len());
    assert!(path_length(&short) <= r.cost);
    assert!(path_length(&short) >= shortest() - 1e-9);
    assert!(short.windows(2).all(|w| ws.segment_free(w[0], w[1])));
    assert_eq!((short[0], *short.last().unwrap()), ([0.0, 0.0], [5.0, 0.0]));
}

#[test]
fn segments_through_an_obstacle_are_rejected_even_with_zero_radius() {
    let polys = rectangle();
    let ws = Workspace { radius: 0.0, ..workspace(&polys) };
    assert!(!ws.segment_free([0.0, 0.0], [5.0, 0.0]));
    assert!(ws.segment_free([0.0, 2.0], [5.0, 2.0]));
}
