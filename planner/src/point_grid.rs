//! A uniform grid of point indices for RRT*'s nearest-node and radius queries.
//!
//! Both queries return exactly what a scan over all points returns (the same distance function,
//! ties going to the lowest index) while visiting only the cells that can hold an answer, so the
//! tree grown with the grid is the tree grown with a linear scan.

use crate::config::MapBounds;
use crate::geometry::{Point, distance};

/// Point indices bucketed by square cells over a rectangle; points outside it go to the nearest
/// border cell.
#[derive(Clone, Debug)]
pub struct PointGrid {
    origin: Point,
    cell: f64,
    cols: usize,
    rows: usize,
    cells: Vec<Vec<usize>>,
}

impl PointGrid {
    /// An empty grid over `bounds` with square cells of side `cell` (> 0).
    pub fn new(bounds: MapBounds, cell: f64) -> Self {
        let count = |extent: f64| ((extent / cell).ceil() as usize).max(1);
        let (cols, rows) = (count(bounds.x_max - bounds.x_min), count(bounds.y_max - bounds.y_min));
        Self {
            origin: [bounds.x_min, bounds.y_min],
            cell,
            cols,
            rows,
            cells: vec![Vec::new(); cols * rows],
        }
    }

    /// Column and row of the cell holding `p` (monotone in each coordinate).
    fn cell_of(&self, p: Point) -> (usize, usize) {
        let index =
            |v: f64, o: f64, n: usize| ((v - o) / self.cell).floor().clamp(0.0, (n - 1) as f64);
        (
            index(p[0], self.origin[0], self.cols) as usize,
            index(p[1], self.origin[1], self.rows) as usize,
        )
    }

    /// Records point `index` at `p`.
    pub fn insert(&mut self, index: usize, p: Point) {
        let (c, r) = self.cell_of(p);
        self.cells[r * self.cols + c].push(index);
    }

    /// The recorded point nearest to `p` (the lowest index among equally near ones); `points`
    /// holds the positions by index. `None` if nothing is recorded.
    pub fn nearest(&self, points: &[Point], p: Point) -> Option<usize> {
        let (c, r) = self.cell_of(p);
        let mut best: Option<(f64, usize)> = None;
        for ring in 0..self.cols.max(self.rows) {
            for (cc, rr) in self.ring(c, r, ring) {
                for &i in &self.cells[rr * self.cols + cc] {
                    let d = distance(points[i], p);
                    if best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                        best = Some((d, i));
                    }
                }
            }
            // A point in ring `ring + 1` or beyond is at least `ring` cells from `p`.
            if best.is_some_and(|(bd, _)| bd < ring as f64 * self.cell * (1.0 - 1e-12)) {
                break;
            }
        }
        best.map(|(_, i)| i)
    }

    /// The cells at Chebyshev distance `ring` from cell `(c, r)` inside the grid.
    fn ring(&self, c: usize, r: usize, ring: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (c, r, k) = (c as isize, r as isize, ring as isize);
        let inside = |cc: isize, rr: isize| {
            (0..self.cols as isize).contains(&cc) && (0..self.rows as isize).contains(&rr)
        };
        (r - k..=r + k)
            .flat_map(move |rr| {
                // Whole edge rows, and only the two side cells of the rows between them.
                let step = if rr == r - k || rr == r + k { 1 } else { 2 * ring };
                (c - k..=c + k).step_by(step).map(move |cc| (cc, rr))
            })
            .filter(move |&(cc, rr)| inside(cc, rr))
            .map(|(cc, rr)| (cc as usize, rr as usize))
    }

    /// Indices of the recorded points within `radius` of `p` (`distance <= radius`), ascending.
    pub fn within(&self, points: &[Point], p: Point, radius: f64) -> Vec<usize> {
        let (c0, r0) = self.cell_of([p[0] - radius, p[1] - radius]);
        let (c1, r1) = self.cell_of([p[0] + radius, p[1] + radius]);
        let mut out: Vec<usize> = (r0..=r1)
            .flat_map(|rr| (c0..=c1).map(move |cc| rr * self.cols + cc))
            .flat_map(|cell| self.cells[cell].iter().copied())
            .filter(|&i| distance(points[i], p) <= radius)
            .collect();
        out.sort_unstable();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn queries_match_a_linear_scan() {
        let bounds = MapBounds { x_min: -1.0, x_max: 7.0, y_min: -3.0, y_max: 3.0 };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut grid = PointGrid::new(bounds, 0.25);
        let mut points: Vec<Point> = Vec::new();
        for i in 0..600 {
            // Some points on a lattice, so that exact ties occur.
            let p = if i % 5 == 0 {
                [(i % 7) as f64 * 0.5, (i % 3) as f64 * 0.5]
            } else {
                [rng.random_range(-1.0..7.0), rng.random_range(-3.0..3.0)]
            };
            grid.insert(points.len(), p);
            points.push(p);
            let q = [rng.random_range(-1.5..7.5), rng.random_range(-3.5..3.5)];
            let scan = (0..points.len())
                .min_by(|&a, &b| distance(points[a], q).total_cmp(&distance(points[b], q)));
            assert_eq!(grid.nearest(&points, q), scan, "nearest to {q:?}");
            let r = rng.random_range(0.0..0.6);
            let scan: Vec<usize> =
                (0..points.len()).filter(|&a| distance(points[a], q) <= r).collect();
            assert_eq!(grid.within(&points, q, r), scan, "within {r} of {q:?}");
        }
    }
}
