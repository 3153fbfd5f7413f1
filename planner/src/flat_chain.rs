//! One plane's flat output as a chain of four integrators (Eq. 93) with piecewise-constant snap.
//!
//! The planner works in the scaled flat coordinate `p = F / S1` (metres), so that
//! `pos = p - c p''` (Eq. 90) and the flat tilt is `p'' / g_eff` (Eq. 91) with `c = S2 / (g l m_a)`
//! and `g_eff = g l m_a / S1`. The snap `p''''` is constant on each segment of the uniform grid,
//! which discretises Eq. 93 exactly (zero-order hold): between knots `p` is a quartic, so the
//! trajectory is known in closed form at every instant, not only at the knots.
//!
//! On one segment every planned quantity is a polynomial in `s = (t - t_k) / h in [0, 1]` whose
//! Bernstein coefficients are linear in the segment's local variables `[p, p', p'', p''', snap]`
//! (knot state and snap). A polynomial lies in the convex hull of its Bernstein coefficients, so
//! bounding the coefficients bounds the quantity for all `t` in the segment, not just at samples.

use model::Params;
use model::flat::FlatMaps;
use model::planar::Plane;

/// Number of local variables of one segment: the knot state `[p, p', p'', p''']` and the snap.
pub const LOCAL: usize = 5;

/// Constants of one plane in the scaled flat coordinate `p = F / S1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneConsts {
    /// The model's flat maps of this plane (Eq. 84-92).
    pub maps: FlatMaps,
    /// `c = S2 / (g l m_a)` \[s^2\]: `pos = p - c p''` (Eq. 90).
    pub c: f64,
    /// `g_eff = g l m_a / S1` \[m/s^2\]: flat tilt `= p'' / g_eff` (Eq. 91).
    pub g_eff: f64,
}

impl PlaneConsts {
    /// The constants of one plane of a robot.
    pub fn new(p: &Params, plane: Plane) -> Self {
        let maps = FlatMaps::new(p, plane);
        Self { maps, c: maps.s2 / maps.mgl, g_eff: maps.mgl / maps.s1 }
    }
}

/// A quantity of one plane that the planner bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Position `p - c p''` (Eq. 90), a quartic on each segment.
    Position,
    /// Velocity `p' - c p'''`, a cubic on each segment.
    Velocity,
    /// Flat tilt `p'' / g_eff` (Eq. 91), a quadratic on each segment.
    Tilt,
}

impl Quantity {
    /// Polynomial degree of the quantity on one segment.
    pub fn degree(self) -> usize {
        match self {
            Quantity::Position => 4,
            Quantity::Velocity => 3,
            Quantity::Tilt => 2,
        }
    }

    /// The quantity at a knot as a linear map of the knot state `[p, p', p'', p''']`.
    pub fn at_knot(self, k: &PlaneConsts) -> [f64; 4] {
        match self {
            Quantity::Position => [1.0, 0.0, -k.c, 0.0],
            Quantity::Velocity => [0.0, 1.0, 0.0, -k.c],
            Quantity::Tilt => [0.0, 0.0, 1.0 / k.g_eff, 0.0],
        }
    }

    /// Monomial coefficients in `s` of the quantity on a segment of length `h`, each a linear
    /// map of the local variables `[p, p', p'', p''', snap]`.
    fn monomial(self, k: &PlaneConsts, h: f64) -> Vec<[f64; LOCAL]> {
        // Derivative j of p at s: sum_i z_{j+i} (s h)^i / i! with z_4 = snap.
        let deriv = |j: usize| -> Vec<[f64; LOCAL]> {
            (0..LOCAL - j)
                .map(|i| {
                    let mut row = [0.0; LOCAL];
                    row[j + i] = h.powi(i as i32) / factorial(i);
                    row
                })
                .collect()
        };
        let combine = |a: Vec<[f64; LOCAL]>, b: Vec<[f64; LOCAL]>, wb: f64| {
            let mut out = a;
            for (r, row) in b.into_iter().enumerate() {
                for (o, v) in out[r].iter_mut().zip(row) {
                    *o += wb * v;
                }
            }
            out
        };
        match self {
            Quantity::Position => combine(deriv(0), deriv(2), -k.c),
            Quantity::Velocity => combine(deriv(1), deriv(3), -k.c),
            Quantity::Tilt => deriv(2).into_iter().map(|row| row.map(|v| v / k.g_eff)).collect(),
        }
    }

    /// Bernstein coefficients of the quantity on a segment of length `h`, each a linear map of
    /// the local variables `[p, p', p'', p''', snap]`. The first and last are the knot values.
    pub fn bernstein(self, k: &PlaneConsts, h: f64) -> Vec<[f64; LOCAL]> {
        let a = self.monomial(k, h);
        let n = a.len() - 1;
        (0..=n)
            .map(|i| {
                let mut row = [0.0; LOCAL];
                for (r, ar) in a.iter().enumerate().take(i + 1) {
                    let w = binomial(i, r) / binomial(n, r);
                    for (o, v) in row.iter_mut().zip(ar) {
                        *o += w * v;
                    }
                }
                row
            })
            .collect()
    }
}

/// The local variables `[p, p', p'', p''', snap]` at the start of a segment of length `h` as a
/// linear map of the segment's five B-spline control points `c_k..c_{k+4}`.
///
/// A quartic spline with simple uniform knots is exactly a chain of integrators with
/// piecewise-constant snap (Eq. 93 under zero-order hold), so the planner's variables are the
/// `N + 4` control points of a uniform quartic B-spline per axis: the dynamics hold by
/// construction and every constraint row touches five neighbouring variables.
pub fn control_point_map(h: f64) -> [[f64; LOCAL]; LOCAL] {
    const DEGREE: usize = 4;
    let mut m = [[0.0; LOCAL]; LOCAL];
    for (j, row) in m.iter_mut().enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            // Derivative j of the cardinal B-spline N_4 at x = 4 - i (right limit), from the
            // truncated-power form N_4(x) = 1/4! sum_l (-1)^l C(5, l) (x - l)_+^4.
            let x = (DEGREE - i) as f64;
            let power = DEGREE - j;
            let sum: f64 = (0..=DEGREE + 1)
                .map(|l| {
                    let d = x - l as f64;
                    let term =
                        if d < 0.0 || (d == 0.0 && power > 0) { 0.0 } else { d.powi(power as i32) };
                    (-1f64).powi(l as i32) * binomial(DEGREE + 1, l) * term
                })
                .sum();
            *v = sum / factorial(power) / h.powi(j as i32);
        }
    }
    m
}

/// `[p, p', p'', p''', p'''']` at `tau` seconds into a segment that starts in knot state `z` with
/// snap `u` (the closed-form quartic).
pub fn evaluate(z: &[f64; 4], u: f64, tau: f64) -> [f64; 5] {
    let local = [z[0], z[1], z[2], z[3], u];
    let mut out = [0.0; 5];
    for (j, o) in out.iter_mut().enumerate() {
        *o = (j..LOCAL).map(|i| local[i] * tau.powi((i - j) as i32) / factorial(i - j)).sum();
    }
    out
}

/// `n!` as a float.
pub(crate) fn factorial(n: usize) -> f64 {
    (1..=n).map(|i| i as f64).product()
}

fn binomial(n: usize, r: usize) -> f64 {
    factorial(n) / (factorial(r) * factorial(n - r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consts() -> PlaneConsts {
        PlaneConsts::new(&Params::default(), Plane::Xz)
    }

    /// Value of quantity `q` at `s` straight from the closed-form quartic.
    fn direct(q: Quantity, k: &PlaneConsts, z: &[f64; 4], u: f64, tau: f64) -> f64 {
        let d = evaluate(z, u, tau);
        match q {
            Quantity::Position => d[0] - k.c * d[2],
            Quantity::Velocity => d[1] - k.c * d[3],
            Quantity::Tilt => d[2] / k.g_eff,
        }
    }

    #[test]
    fn bernstein_form_reproduces_the_polynomial() {
        let k = consts();
        let (z, u, h) = ([0.3, -0.2, 0.7, 4.0], 250.0, 0.04);
        for q in [Quantity::Position, Quantity::Velocity, Quantity::Tilt] {
            let b = q.bernstein(&k, h);
            let n = q.degree();
            assert_eq!(b.len(), n + 1);
            let local = [z[0], z[1], z[2], z[3], u];
            let coef: Vec<f64> =
                b.iter().map(|row| row.iter().zip(&local).map(|(a, v)| a * v).sum()).collect();
            for s in [0.0f64, 0.25, 0.5, 0.9, 1.0] {
                let bern: f64 = (0..=n)
                    .map(|i| {
                        binomial(n, i) * s.powi(i as i32) * (1.0 - s).powi((n - i) as i32) * coef[i]
                    })
                    .sum();
                let want = direct(q, &k, &z, u, s * h);
                assert!((bern - want).abs() < 1e-12 * (1.0 + want.abs()), "{q:?} s={s}");
            }
        }
    }

    #[test]
    fn control_points_give_a_c3_spline_with_the_known_knot_values() {
        let h = 0.05;
        let m = control_point_map(h);
        // p at a knot is (c0 + 11 c1 + 11 c2 + c3) / 24 (the cardinal quartic B-spline).
        let want = [1.0 / 24.0, 11.0 / 24.0, 11.0 / 24.0, 1.0 / 24.0, 0.0];
        for (a, b) in m[0].iter().zip(want) {
            assert!((a - b).abs() < 1e-15);
        }
        // Stepping segment k's start state by h with its snap lands on segment k+1's start
        // state for any control points: continuity of p..p''' (C3).
        let c = [0.3, -1.2, 2.0, 0.7, -0.4, 1.9];
        let local = |k: usize| -> [f64; LOCAL] {
            std::array::from_fn(|j| (0..LOCAL).map(|i| m[j][i] * c[k + i]).sum())
        };
        let (l0, l1) = (local(0), local(1));
        let end = evaluate(&[l0[0], l0[1], l0[2], l0[3]], l0[4], h);
        for j in 0..4 {
            assert!((end[j] - l1[j]).abs() < 1e-9 * (1.0 + l1[j].abs()), "derivative {j}");
        }
        // Constant control points: rest, zero snap.
        let rest: Vec<f64> = (0..LOCAL).map(|j| m[j].iter().sum::<f64>()).collect();
        assert!((rest[0] - 1.0).abs() < 1e-15);
        assert!(rest[1..].iter().all(|v| v.abs() < 1e-9));
    }
}
