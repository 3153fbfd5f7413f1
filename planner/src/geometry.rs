//! Planar geometry: convex polygons, distances, and separating half-planes.
//!
//! An obstacle is a convex polygon `P`; with footprint radius `r` the robot's centre must keep
//! `dist(centre, P) >= r` (the inflated obstacle is the Minkowski sum of `P` and a disc of radius
//! `r`, with rounded corners). A half-plane `n . z >= n . b + r` with `n` a unit outward normal
//! of `P` at `b` keeps every point of it at distance `>= r` from `P`, which is how obstacles enter
//! the linear program ([`separating_halfplane`]).

/// A point or vector in the plane \[m\].
pub type Point = [f64; 2];

fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: Point, b: Point) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: Point, b: Point) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Euclidean distance between two points.
pub fn distance(a: Point, b: Point) -> f64 {
    let d = sub(a, b);
    d[0].hypot(d[1])
}

/// The closest point to `p` on the segment `a b`.
pub fn closest_on_segment(p: Point, a: Point, b: Point) -> Point {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    if len2 == 0.0 {
        return a;
    }
    let t = (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0);
    [a[0] + t * ab[0], a[1] + t * ab[1]]
}

/// Whether the closed segments `a b` and `c d` intersect (touching counts).
fn segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool {
    let o = |p: Point, q: Point, r: Point| cross(sub(q, p), sub(r, p));
    let on = |p: Point, q: Point, r: Point| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// Why a list of vertices is not a usable convex polygon.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PolygonError {
    /// Fewer than three vertices.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// A coordinate is NaN or infinite.
    #[error("vertex {0} is not finite")]
    NotFinite(usize),
    /// The vertices do not turn the same way at every corner (or three are collinear).
    #[error("the vertices are not strictly convex (at vertex {0})")]
    NotConvex(usize),
    /// A rectangle with a side that is not positive.
    #[error("rectangle size [{0}, {1}] must be positive")]
    BadSize(f64, f64),
}

/// A strictly convex polygon with counter-clockwise vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<Point>,
    /// Bounding box `[x_min, y_min, x_max, y_max]` of the vertices.
    bbox: [f64; 4],
}

fn bounding_box(points: &[Point]) -> [f64; 4] {
    points
        .iter()
        .fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |b, p| {
            [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
        })
}

impl ConvexPolygon {
    /// A polygon from vertices in either orientation; rejects non-convex or degenerate input.
    pub fn new(mut vertices: Vec<Point>) -> Result<Self, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices(n));
        }
        if let Some(i) = vertices.iter().position(|v| !v[0].is_finite() || !v[1].is_finite()) {
            return Err(PolygonError::NotFinite(i));
        }
        let turn = |vs: &[Point], i: usize| {
            let (a, b, c) = (vs[i], vs[(i + 1) % n], vs[(i + 2) % n]);
            cross(sub(b, a), sub(c, b))
        };
        let sign = turn(&vertices, 0).signum();
        for i in 0..n {
            if sign == 0.0 || turn(&vertices, i).signum() != sign {
                return Err(PolygonError::NotConvex((i + 1) % n));
            }
        }
        // Strict convexity per corner does not exclude a star that winds twice: the exterior
        // angles of a simple convex polygon sum to one full turn.
        let winding: f64 = (0..n)
            .map(|i| {
                let (a, b, c) = (vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]);
                let (u, w) = (sub(b, a), sub(c, b));
                cross(u, w).atan2(dot(u, w))
            })
            .sum();
        if (winding.abs() - std::f64::consts::TAU).abs() > 1e-6 {
            return Err(PolygonError::NotConvex(0));
        }
        if sign < 0.0 {
            vertices.reverse();
        }
        Ok(Self::from_ccw(vertices))
    }

    fn from_ccw(vertices: Vec<Point>) -> Self {
        let bbox = bounding_box(&vertices);
        Self { vertices, bbox }
    }

    /// A rectangle of `size = [width, height]` centred at `center`, rotated by `angle` radians.
    pub fn rectangle(center: Point, size: [f64; 2], angle: f64) -> Result<Self, PolygonError> {
        if !(size[0] > 0.0 && size[1] > 0.0) {
            return Err(PolygonError::BadSize(size[0], size[1]));
        }
        let (s, c) = angle.sin_cos();
        let (hx, hy) = (size[0] / 2.0, size[1] / 2.0);
        let corners = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
        Self::new(
            corners
                .iter()
                .map(|[u, v]| [center[0] + c * u - s * v, center[1] + s * u + c * v])
                .collect(),
        )
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// Whether the bounding boxes of the polygon and of `points` are more than `r` apart on
    /// some axis: then the points' convex hull is farther than `r` from the polygon (a cheap
    /// sufficient test before [`closest_pair`]).
    pub fn box_clear_of(&self, points: &[Point], r: f64) -> bool {
        let [x0, y0, x1, y1] = self.bbox;
        let [px0, py0, px1, py1] = bounding_box(points);
        px1 + r < x0 || px0 - r > x1 || py1 + r < y0 || py0 - r > y1
    }

    /// Whether the convex hull of `points` comes closer than `r` to the polygon or overlaps it.
    pub fn within(&self, points: &[Point], r: f64) -> bool {
        !self.box_clear_of(points, r)
            && closest_pair(points, self).is_none_or(|(a, b)| distance(a, b) < r)
    }

    fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Whether `p` is inside or on the boundary.
    pub fn contains(&self, p: Point) -> bool {
        self.edges().all(|(a, b)| cross(sub(b, a), sub(p, a)) >= 0.0)
    }

    /// The closest point of the polygon (boundary or interior) to `p`.
    pub fn closest_point(&self, p: Point) -> Point {
        if self.contains(p) {
            return p;
        }
        self.edges()
            .map(|(a, b)| closest_on_segment(p, a, b))
            .min_by(|u, v| distance(*u, p).total_cmp(&distance(*v, p)))
            .expect("a polygon has edges")
    }

    /// Distance from `p` to the polygon (zero inside).
    pub fn distance(&self, p: Point) -> f64 {
        distance(self.closest_point(p), p)
    }

    /// Distance from the segment `a b` to the polygon (zero if they touch).
    pub fn segment_distance(&self, a: Point, b: Point) -> f64 {
        closest_pair(&[a, b], self).map_or(0.0, |(u, v)| distance(u, v))
    }

    /// The polygon with every edge pushed out by `r` (it contains the rounded inflation).
    pub fn offset(&self, r: f64) -> ConvexPolygon {
        let n = self.vertices.len();
        let line = |i: usize| {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let d = sub(b, a);
            let len = d[0].hypot(d[1]);
            let normal = [d[1] / len, -d[0] / len];
            (normal, dot(normal, a) + r)
        };
        let vertices = (0..n)
            .map(|i| {
                let ((n1, c1), (n2, c2)) = (line((i + n - 1) % n), line(i));
                let det = cross(n1, n2);
                [(c1 * n2[1] - c2 * n1[1]) / det, (n1[0] * c2 - n2[0] * c1) / det]
            })
            .collect();
        ConvexPolygon::from_ccw(vertices)
    }
}

/// Convex hull of a few points, counter-clockwise (one or two points for degenerate input).
pub fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut pts: Vec<Point> = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<Point> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(
                    sub(hull[hull.len() - 1], hull[hull.len() - 2]),
                    sub(p, hull[hull.len() - 2]),
                ) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Closest points `(a, b)` between the convex hull of `points` and `poly`, or `None` if they
/// touch or overlap.
pub fn closest_pair(points: &[Point], poly: &ConvexPolygon) -> Option<(Point, Point)> {
    let hull = convex_hull(points);
    let edges = |vs: &[Point]| -> Vec<(Point, Point)> {
        match vs.len() {
            1 => vec![(vs[0], vs[0])],
            2 => vec![(vs[0], vs[1])],
            n => (0..n).map(|i| (vs[i], vs[(i + 1) % n])).collect(),
        }
    };
    let hull_edges = edges(&hull);
    let poly_edges = edges(poly.vertices());
    let hull_contains = |p: Point| {
        hull.len() >= 3 && hull_edges.iter().all(|&(a, b)| cross(sub(b, a), sub(p, a)) >= 0.0)
    };
    let overlap = hull.iter().any(|&p| poly.contains(p))
        || poly.vertices().iter().any(|&p| hull_contains(p))
        || hull_edges
            .iter()
            .any(|&(a, b)| poly_edges.iter().any(|&(c, d)| segments_intersect(a, b, c, d)));
    if overlap {
        return None;
    }
    let from_hull = hull.iter().map(|&p| (p, poly.closest_point(p)));
    let from_poly = poly
        .vertices()
        .iter()
        .flat_map(|&q| hull_edges.iter().map(move |&(a, b)| (closest_on_segment(q, a, b), q)));
    from_hull.chain(from_poly).min_by(|u, v| distance(u.0, u.1).total_cmp(&distance(v.0, v.1)))
}

/// A half-plane `normal . z >= support` (`normal` a unit vector pointing away from `poly`,
/// `support = max over poly of normal . z`) that contains the convex hull of `points`, from their
/// closest pair; `None` if the hull touches the polygon.
pub fn separating_halfplane(points: &[Point], poly: &ConvexPolygon) -> Option<(Point, f64)> {
    let (a, b) = closest_pair(points, poly)?;
    let d = distance(a, b);
    let normal = [(a[0] - b[0]) / d, (a[1] - b[1]) / d];
    Some((normal, dot(normal, b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square() -> ConvexPolygon {
        ConvexPolygon::rectangle([0.5, 0.5], [1.0, 1.0], 0.0).unwrap()
    }

    #[test]
    fn distances_to_a_square() {
        let sq = unit_square();
        assert!(sq.contains([0.5, 0.5]));
        assert_eq!(sq.distance([0.5, 0.5]), 0.0);
        assert!((sq.distance([2.0, 0.5]) - 1.0).abs() < 1e-12);
        assert!((sq.distance([2.0, 2.0]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((sq.segment_distance([-1.0, 2.0], [2.0, 2.0]) - 1.0).abs() < 1e-12);
        assert_eq!(sq.segment_distance([-1.0, 0.5], [2.0, 0.5]), 0.0);
    }

    #[test]
    fn rejects_bad_polygons() {
        assert_eq!(
            ConvexPolygon::new(vec![[0.0, 0.0], [1.0, 0.0]]),
            Err(PolygonError::TooFewVertices(2))
        );
        let dart = vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [1.0, 2.0]];
        assert!(matches!(ConvexPolygon::new(dart), Err(PolygonError::NotConvex(_))));
        let line = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(matches!(ConvexPolygon::new(line), Err(PolygonError::NotConvex(_))));
        let pentagram: Vec<Point> = (0..5)
            .map(|i| {
                let a = std::f64::consts::TAU * (2 * i) as f64 / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(matches!(ConvexPolygon::new(pentagram), Err(PolygonError::NotConvex(_))));
        assert!(ConvexPolygon::rectangle([0.0, 0.0], [0.0, 1.0], 0.0).is_err());
    }

    #[test]
    fn clockwise_input_is_reoriented() {
        let cw = ConvexPolygon::new(vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]).unwrap();
        assert!(cw.contains([0.5, 0.5]));
        assert!(!cw.contains([1.5, 0.5]));
    }

    #[test]
    fn offset_square_contains_the_rounded_inflation() {
        let big = unit_square().offset(0.25);
        for v in big.vertices() {
            assert!((v[0] - 0.5).abs() - 0.75 < 1e-12 && (v[1] - 0.5).abs() - 0.75 < 1e-12);
        }
        assert!(big.contains([1.2, 0.5]) && !big.contains([1.3, 0.5]));
    }

    #[test]
    fn separating_halfplane_separates() {
        let sq = unit_square();
        let pts = [[2.0, 2.0], [3.0, 2.5], [2.5, 1.5]];
        let (n, support) = separating_halfplane(&pts, &sq).unwrap();
        for p in pts {
            assert!(dot(n, p) >= support + 0.5);
        }
        for v in sq.vertices() {
            assert!(dot(n, *v) <= support + 1e-12);
        }
        assert!(separating_halfplane(&[[0.5, 2.0], [0.5, -1.0]], &sq).is_none());
    }
}
