//! RRT* in the plane (Karaman and Frazzoli 2011) and greedy path shortcutting.
//!
//! Samples are drawn from a seeded ChaCha8 generator (the goal with probability `goal_bias`,
//! else uniformly in the free map); the nearest node is extended by at most `step_size`; the new
//! node takes the cheapest collision-free parent among the nodes within
//! `r_n = min(gamma sqrt(ln n / n), step_size)` (the shrinking radius for dimension 2) and then
//! rewires those neighbours through itself when that is cheaper. After the budget the path is
//! the cheapest collision-free connection of a node to the goal. A segment is collision-free when
//! it keeps the footprint radius from every obstacle.

use crate::config::{MapBounds, RrtConfig};
use crate::geometry::{ConvexPolygon, Point, distance};
use crate::point_grid::PointGrid;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The search tree.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tree {
    /// Node positions; node 0 is the start.
    pub nodes: Vec<Point>,
    /// Parent of each node (`None` for the start).
    pub parents: Vec<Option<usize>>,
    /// Path length from the start to each node \[m\].
    pub costs: Vec<f64>,
}

/// A path found by RRT*.
#[derive(Clone, Debug, PartialEq)]
pub struct RrtPath {
    /// The tree after the whole budget.
    pub tree: Tree,
    /// Waypoints from start to goal.
    pub path: Vec<Point>,
    /// Length of the path \[m\].
    pub cost: f64,
}

/// The obstacle field a robot of some footprint moves in.
#[derive(Clone, Copy, Debug)]
pub struct Workspace<'a> {
    /// Obstacles (not inflated).
    pub polygons: &'a [ConvexPolygon],
    /// Footprint radius \[m\].
    pub radius: f64,
    /// Where the robot's centre may be (the map minus the footprint radius).
    pub bounds: MapBounds,
}

impl Workspace<'_> {
    /// Whether the straight segment misses every obstacle by at least the footprint radius
    /// (touching counts as a collision, also with a zero radius).
    pub fn segment_free(&self, a: Point, b: Point) -> bool {
        self.polygons.iter().all(|p| !p.within(&[a, b], self.radius))
    }
}

/// Length of a polyline \[m\].
pub fn path_length(path: &[Point]) -> f64 {
    path.windows(2).map(|w| distance(w[0], w[1])).sum()
}

/// RRT* from `start` to `goal`; if no node connects to the goal within the budget, the tree
/// grown is returned as the error.
pub fn rrt_star(
    start: Point,
    goal: Point,
    ws: &Workspace,
    cfg: &RrtConfig,
) -> Result<RrtPath, Tree> {
    let b = ws.bounds;
    let area = (b.x_max - b.x_min) * (b.y_max - b.y_min);
    // Karaman and Frazzoli's bound for d = 2: gamma > 2 (1 + 1/d)^(1/d) (area / pi)^(1/d).
    let gamma = cfg.gamma.unwrap_or(1.1 * 2.0 * (1.5 * area / std::f64::consts::PI).sqrt());
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut tree = Tree { nodes: vec![start], parents: vec![None], costs: vec![0.0] };
    let mut children: Vec<Vec<usize>> = vec![Vec::new()];
    // Cells of half a step: a rewiring disc (radius <= step) spans at most 5 x 5 of them.
    let mut grid = PointGrid::new(b, cfg.step_size / 2.0);
    grid.insert(0, start);
    for _ in 0..cfg.max_iterations {
        let sample = if rng.random::<f64>() < cfg.goal_bias {
            goal
        } else {
            [rng.random_range(b.x_min..b.x_max), rng.random_range(b.y_min..b.y_max)]
        };
        let nearest = grid.nearest(&tree.nodes, sample).expect("the tree has its root");
        let from = tree.nodes[nearest];
        let d = distance(from, sample);
        if d < 1e-9 {
            continue;
        }
        let s = (cfg.step_size / d).min(1.0);
        let new = [from[0] + s * (sample[0] - from[0]), from[1] + s * (sample[1] - from[1])];
        if !ws.segment_free(from, new) {
            continue;
        }
        let n = tree.nodes.len() as f64 + 1.0;
        let radius = (gamma * (n.ln() / n).sqrt()).min(cfg.step_size);
        let near = grid.within(&tree.nodes, new, radius);
        // Cheapest collision-free parent among the neighbours and the nearest node (whose
        // segment is already checked).
        let mut candidates: Vec<(usize, f64)> = near
            .iter()
            .chain(std::iter::once(&nearest))
            .map(|&i| (i, tree.costs[i] + distance(tree.nodes[i], new)))
            .collect();
        candidates.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (parent, cost) = candidates
            .into_iter()
            .find(|&(i, _)| i == nearest || ws.segment_free(tree.nodes[i], new))
            .expect("the nearest node is a valid parent");
        let id = tree.nodes.len();
        grid.insert(id, new);
        tree.nodes.push(new);
        tree.parents.push(Some(parent));
        tree.costs.push(cost);
        children.push(Vec::new());
        children[parent].push(id);
        // Rewire the neighbours through the new node when that is shorter.
        for &i in &near {
            let through = cost + distance(new, tree.nodes[i]);
            if through + 1e-12 < tree.costs[i] && ws.segment_free(new, tree.nodes[i]) {
                let old = tree.parents[i].expect("only the root has no parent, and it costs 0");
                children[old].retain(|&c| c != i);
                children[id].push(i);
                tree.parents[i] = Some(id);
                let delta = tree.costs[i] - through;
                let mut stack = vec![i];
                while let Some(j) = stack.pop() {
                    tree.costs[j] -= delta;
                    stack.extend_from_slice(&children[j]);
                }
            }
        }
    }
    let best = (0..tree.nodes.len())
        .filter(|&i| {
            distance(tree.nodes[i], goal) <= cfg.step_size && ws.segment_free(tree.nodes[i], goal)
        })
        .min_by(|&i, &j| {
            let ci = tree.costs[i] + distance(tree.nodes[i], goal);
            let cj = tree.costs[j] + distance(tree.nodes[j], goal);
            ci.total_cmp(&cj)
        });
    let Some(best) = best else { return Err(tree) };
    let mut path = vec![goal];
    let mut at = Some(best);
    while let Some(i) = at {
        if path.last() != Some(&tree.nodes[i]) {
            path.push(tree.nodes[i]);
        }
        at = tree.parents[i];
    }
    path.reverse();
    let cost = path_length(&path);
    Ok(RrtPath { tree, path, cost })
}

/// Greedy shortcutting: from each waypoint jump to the farthest later waypoint that is directly
/// reachable without collision.
pub fn shortcut(path: &[Point], ws: &Workspace) -> Vec<Point> {
    let mut out = vec![path[0]];
    let mut i = 0;
    while i + 1 < path.len() {
        let j =
            (i + 1..path.len()).rev().find(|&j| ws.segment_free(path[i], path[j])).unwrap_or(i + 1);
        out.push(path[j]);
        i = j;
    }
    out
}
