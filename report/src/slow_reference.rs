//! The non-optimal reference of Figure 9: the same path as the time-optimal reference, timed by
//! a quintic rest-to-rest profile `s(t) = L (10 u^3 - 15 u^4 + 6 u^5)`, `u = t / T`, with the
//! shortest `T` for which no axis exceeds `v_max` (the speed bound of the planner).
//!
//! The quintic's peak path speed is `1.875 L / T` at `u = 1/2`, so `T = 1.875 L c / v_max`
//! where `c <= 1` is the largest axis share `max(|dx|, |dy|) / ds` along the path.

use planner::geometry::Point;

/// Peak of `ds/dt` of the quintic profile in units of `L / T`.
const PEAK_SPEED: f64 = 1.875;

/// A path timed by the quintic rest-to-rest profile.
#[derive(Clone, Debug, PartialEq)]
pub struct QuinticAlongPath {
    path: Vec<Point>,
    cumulative: Vec<f64>,
    duration: f64,
}

impl QuinticAlongPath {
    /// The profile along `path` for the per-axis speed bound `v_max`; `None` if the path has
    /// no length or `v_max` is not positive.
    pub fn new(path: &[Point], v_max: f64) -> Option<Self> {
        let mut points: Vec<Point> = Vec::with_capacity(path.len());
        for p in path {
            if points.last() != Some(p) {
                points.push(*p);
            }
        }
        let mut cumulative = vec![0.0];
        let mut share: f64 = 0.0;
        for w in points.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = dx.hypot(dy);
            share = share.max(dx.abs().max(dy.abs()) / len);
            cumulative.push(cumulative.last().copied().unwrap_or(0.0) + len);
        }
        let length = *cumulative.last()?;
        if !(length > 0.0 && v_max > 0.0 && v_max.is_finite()) {
            return None;
        }
        let duration = PEAK_SPEED * length * share / v_max;
        Some(Self { path: points, cumulative, duration })
    }

    /// Arrival time `T` \[s\].
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Path length `L` \[m\].
    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// Position and velocity at time `t` (at rest before 0 and after `T`).
    pub fn sample(&self, t: f64) -> (Point, Point) {
        let u = (t / self.duration).clamp(0.0, 1.0);
        let length = self.length();
        let s = length * u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
        let ds = length / self.duration * 30.0 * u * u * (1.0 - u) * (1.0 - u);
        let i = self.cumulative.partition_point(|&c| c <= s).clamp(1, self.path.len() - 1);
        let (a, b) = (self.path[i - 1], self.path[i]);
        let seg = self.cumulative[i] - self.cumulative[i - 1];
        let f = ((s - self.cumulative[i - 1]) / seg).clamp(0.0, 1.0);
        let dir = [(b[0] - a[0]) / seg, (b[1] - a[1]) / seg];
        ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], [ds * dir[0], ds * dir[1]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_move_peaks_at_v_max_per_axis_and_ends_at_rest() {
        let q = QuinticAlongPath::new(&[[0.0, 0.0], [2.5, 2.5], [5.0, 5.0]], 0.3).expect("path");
        // Scenario 1: L = 5 sqrt(2), axis share 1/sqrt(2): T = 1.875 * 5 / 0.3.
        assert!((q.duration() - 31.25).abs() < 1e-9);
        let n = 10_000;
        let peak = (0..=n)
            .map(|k| q.sample(q.duration() * k as f64 / n as f64).1)
            .map(|v| v[0].abs().max(v[1].abs()))
            .fold(0.0, f64::max);
        assert!((peak - 0.3).abs() < 1e-6, "peak axis speed {peak}");
        let (end, v_end) = q.sample(q.duration() + 1.0);
        assert!((end[0] - 5.0).abs() < 1e-12 && (end[1] - 5.0).abs() < 1e-12);
        assert_eq!(v_end, [0.0, 0.0]);
        let (mid, _) = q.sample(q.duration() / 2.0);
        assert!((mid[0] - 2.5).abs() < 1e-9, "symmetric profile passes the middle at T/2");
    }

    #[test]
    fn degenerate_paths_are_refused() {
        assert!(QuinticAlongPath::new(&[[1.0, 1.0], [1.0, 1.0]], 0.3).is_none());
        assert!(QuinticAlongPath::new(&[[0.0, 0.0], [1.0, 0.0]], 0.0).is_none());
    }
}
