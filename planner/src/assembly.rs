//! The rows of the programs of [`crate::lp`] at one horizon: variable layout, scaling and the
//! constraint and objective data handed to clarabel.
//!
//! Variables per axis: the velocity-level control points `e_j = (c_{j+1} - c_j) / h` (divided
//! by `v_max`) and the position control points `c_j` (divided by the map size), tied by the
//! sparse chain `c_{j+1} = c_j + h e_j`. Speed and tilt rows then involve only neighbouring `e`
//! and have right-hand sides of order `1e-2..1`, whereas over the positions alone they would be
//! third differences with right-hand sides near `1e-5`, below what the solver's tolerances
//! resolve. Every row is divided by its largest coefficient.
//!
//! A program whose rows need positions only at the two boundary knots (no map rows, no
//! half-planes: Algorithm 1 without obstacles, the axes of Algorithm 2 and of the relaxations)
//! keeps only `c_0` of the position control points and writes `c_N = c_0 + h sum_{j < N} e_j`
//! into the end's position row: about 18 % fewer rows and columns than with the chain.

use crate::flat_chain::{LOCAL, Quantity, control_point_map};
use crate::lp::{AxisSolution, Mode, Problem};
use clarabel::algebra::CscMatrix;

/// Rows of `A x + s = b` with `s` in a cone, as triplets.
#[derive(Default)]
pub(crate) struct Rows {
    pub rows: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
    pub rhs: Vec<f64>,
}

impl Rows {
    /// Appends the row `coeffs . x (op) rhs` divided by its largest coefficient, so that every
    /// row has entries of order one whatever the step (derivative rows carry `1 / h^j`);
    /// zero coefficients are dropped.
    pub(crate) fn push(&mut self, coeffs: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        let r = self.rhs.len();
        let first = self.vals.len();
        for (c, v) in coeffs.into_iter().filter(|(_, v)| *v != 0.0) {
            self.rows.push(r);
            self.cols.push(c);
            self.vals.push(v);
        }
        let norm = self.vals[first..].iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let norm = if norm > 0.0 { norm } else { 1.0 };
        self.vals[first..].iter_mut().for_each(|v| *v /= norm);
        self.rhs.push(rhs / norm);
    }

    /// `A x - b` of these rows.
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        let mut out: Vec<f64> = self.rhs.iter().map(|b| -b).collect();
        for ((&r, &c), &v) in self.rows.iter().zip(&self.cols).zip(&self.vals) {
            out[r] += v * x[c];
        }
        out
    }
}

/// The constraints `A x + s = b` of a program over `n` columns: the equality rows first (`s` in
/// the zero cone), then the inequality rows (`s >= 0`). Returns `A`, `b` and the number of
/// equality rows.
pub(crate) fn stack(eq: Rows, ineq: Rows, n: usize) -> (CscMatrix<f64>, Vec<f64>, usize) {
    let m_eq = eq.rhs.len();
    let m = m_eq + ineq.rhs.len();
    let mut row_of = eq.rows;
    row_of.extend(ineq.rows.iter().map(|r| r + m_eq));
    let mut col_of = eq.cols;
    col_of.extend(ineq.cols);
    let mut vals = eq.vals;
    vals.extend(ineq.vals);
    let mut rhs = eq.rhs;
    rhs.extend(ineq.rhs);
    (csc_from_row_major(m, n, &row_of, &col_of, &vals), rhs, m_eq)
}

/// The `m x n` matrix of triplets listed in increasing row order (as [`Rows`] emits them) in
/// compressed-column form, by a counting sort over the columns: stable, so each column's rows
/// stay increasing, and linear in the entries where a comparison sort of the triplets would
/// cost more than a tenth of a solve here. Entries repeating a (row, column) pair are summed.
pub(crate) fn csc_from_row_major(
    m: usize,
    n: usize,
    rows: &[usize],
    cols: &[usize],
    vals: &[f64],
) -> CscMatrix<f64> {
    debug_assert!(rows.windows(2).all(|w| w[0] <= w[1]), "triplets in row order");
    let mut colptr = vec![0; n + 1];
    for &c in cols {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let mut next = colptr.clone();
    let (mut rowval, mut nzval) = (vec![0; vals.len()], vec![0.0; vals.len()]);
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
        let slot = next[c];
        if slot > colptr[c] && rowval[slot - 1] == r {
            nzval[slot - 1] += v;
            continue;
        }
        rowval[slot] = r;
        nzval[slot] = v;
        next[c] += 1;
    }
    // Close the gaps that summed repeats left.
    let mut write = 0;
    for c in 0..n {
        let (from, to) = (colptr[c], next[c]);
        colptr[c] = write;
        for i in from..to {
            rowval[write] = rowval[i];
            nzval[write] = nzval[i];
            write += 1;
        }
    }
    colptr[n] = write;
    rowval.truncate(write);
    nzval.truncate(write);
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// A row over one segment's variables: coefficient of the position control point `c_k` and of
/// the velocity control points `e_k..e_{k+3}` (physical units).
#[derive(Clone, Copy, Debug)]
struct Template {
    c: f64,
    e: [f64; 4],
}

impl Template {
    /// The row `local . [p, p', p'', p''', snap]` at the start of a segment of length `h`.
    ///
    /// Over the position control points it reads `r . c_{k..k+4}` with `r = local . M`
    /// ([`control_point_map`]); the rows of `M` for derivatives sum to zero and that of `p` to
    /// one, so `r . c = local_0 c_k + h sum_l (sum_{i > l} r_i) e_{k+l}` with
    /// `e_j = (c_{j+1} - c_j) / h`.
    fn new(local: &[f64; LOCAL], h: f64) -> Self {
        let m = control_point_map(h);
        let r: [f64; LOCAL] = std::array::from_fn(|i| (0..LOCAL).map(|j| local[j] * m[j][i]).sum());
        Self { c: local[0], e: std::array::from_fn(|l| h * r[l + 1..].iter().sum::<f64>()) }
    }

    /// The template of the unit vector `j` of `[p, p', p'', p''', snap]`.
    fn unit(j: usize, h: f64) -> Self {
        let mut u = [0.0; LOCAL];
        u[j] = 1.0;
        Self::new(&u, h)
    }

    fn apply(&self, c: f64, e: &[f64]) -> f64 {
        self.c * c + self.e.iter().zip(e).map(|(a, b)| a * b).sum::<f64>()
    }
}

/// Columns and scaling of one program. Per axis: velocity control points `e_0..e_{N+2}`
/// (scaled by `v_max`), then position control points `c_0..c_{N+3}` (scaled by the map size),
/// or `c_0` alone without the chain.
pub(crate) struct Layout {
    segments: usize,
    /// Whether `c_1..c_{N+3}` are columns tied by the chain rows.
    chain: bool,
    /// First column of each axis, if the program contains it.
    pub base: [Option<usize>; 2],
    /// Physical size of one unit of `e` (`v_max`) and of `c` (map size) per axis.
    scale_e: f64,
    scale_c: [f64; 2],
    /// The margin column in [`Mode::Margin`] and [`Mode::Aim`].
    pub margin: Option<usize>,
    /// Number of columns.
    pub n_var: usize,
}

impl Layout {
    /// The columns of a program over the axes `contains` selects; `chain` whether its rows
    /// need positions between the boundary knots.
    pub fn new(
        problem: &Problem,
        contains: impl Fn(usize) -> bool,
        mode: Mode,
        chain: bool,
    ) -> Self {
        let mut base = [None; 2];
        let mut n_var = 0;
        let positions = if chain { problem.segments + 4 } else { 1 };
        for (a, b) in base.iter_mut().enumerate() {
            if contains(a) {
                *b = Some(n_var);
                n_var += problem.segments + 3 + positions;
            }
        }
        let margin = mode.has_margin().then_some(n_var);
        n_var += usize::from(margin.is_some());
        let scale_c = problem.bounds.map(|[lo, hi]| (hi - lo).max(1.0));
        Self {
            segments: problem.segments,
            chain,
            base,
            scale_e: problem.v_max,
            scale_c,
            margin,
            n_var,
        }
    }

    fn e(&self, a: usize, j: usize) -> usize {
        self.base[a].expect("axis in program") + j
    }

    fn c(&self, a: usize, j: usize) -> usize {
        debug_assert!(self.chain || j == 0, "c_{j} is no column without the chain");
        self.base[a].expect("axis in program") + self.segments + 3 + j
    }

    /// Columns and scaled coefficients of a template on segment (or knot) `k` of axis `a`;
    /// velocity points past the last one only ever carry zero coefficients. Without the chain,
    /// `c_k` is `c_0 + h sum_{j < k} e_j`.
    fn cols(
        &self,
        a: usize,
        k: usize,
        t: &Template,
        factor: f64,
        h: f64,
    ) -> impl Iterator<Item = (usize, f64)> + Clone {
        let position_col = if self.chain { self.c(a, k) } else { self.c(a, 0) };
        let position = (position_col, factor * t.c * self.scale_c[a]);
        let prefix = if self.chain || t.c == 0.0 { 0 } else { k };
        let summed = (0..prefix).map(move |j| (self.e(a, j), factor * t.c * h * self.scale_e));
        let velocity = (0..4)
            .filter(move |l| k + l < self.segments + 3)
            .map(move |l| (self.e(a, k + l), factor * t.e[l] * self.scale_e));
        std::iter::once(position).chain(summed).chain(velocity)
    }
}

/// The equality rows (position chain and boundary states) and the inequality rows (limits, map
/// bounds if `map_rows`, obstacle half-planes) of the program laid out by `lay` at step `h`.
pub(crate) fn rows(problem: &Problem, lay: &Layout, h: f64, map_rows: bool) -> (Rows, Rows) {
    let mut eq = Rows::default();
    let mut ineq = Rows::default();
    let n = problem.segments;
    for a in (0..2).filter(|&a| lay.base[a].is_some()) {
        let k = &problem.planes[a];
        // Position chain c_{j+1} = c_j + h e_j.
        let sc = lay.scale_c[a];
        for j in (0..n + 3).filter(|_| lay.chain) {
            eq.push(
                [(lay.c(a, j + 1), sc), (lay.c(a, j), -sc), (lay.e(a, j), -h * lay.scale_e)],
                0.0,
            );
        }
        // Boundary states: position and velocity given, tilt and tilt rate zero.
        for (knot, b) in [(0, problem.start[a]), (n, problem.end[a])] {
            for (j, v) in [b.pos, b.vel, 0.0, 0.0].into_iter().enumerate() {
                eq.push(lay.cols(a, knot, &Template::unit(j, h), 1.0, h), v);
            }
        }
        let [lo, hi] = problem.bounds[a];
        let mut limits = vec![
            (Quantity::Tilt, -problem.phi_max, problem.phi_max, lay.margin),
            (Quantity::Velocity, -problem.v_max, problem.v_max, lay.margin),
        ];
        if map_rows {
            limits.push((Quantity::Position, lo, hi, None));
        }
        for (quantity, lo, hi, margin) in limits {
            let bern = quantity.bernstein(k, h);
            let degree = bern.len() - 1;
            let interior: Vec<Template> =
                bern[1..degree].iter().map(|r| Template::new(r, h)).collect();
            // Tilt is a quadratic spline: its interior coefficients are its control points,
            // whose hull contains the knot values, so knot rows would be redundant.
            let knot = (quantity != Quantity::Tilt).then(|| {
                let z = quantity.at_knot(k);
                Template::new(&[z[0], z[1], z[2], z[3], 0.0], h)
            });
            for seg in 0..n {
                let knot_row = knot.as_ref().filter(|_| seg > 0);
                for t in knot_row.into_iter().chain(&interior) {
                    let coeffs = lay.cols(a, seg, t, 1.0, h);
                    for (sign, rhs) in [(1.0, hi), (-1.0, -lo)] {
                        // With a margin s the (symmetric) limit becomes (1 + s) times itself.
                        let extra = margin.map(|s| (s, -rhs));
                        let signed = coeffs.clone().map(move |(c, v)| (c, sign * v));
                        ineq.push(signed.chain(extra), rhs);
                    }
                }
            }
        }
    }
    if lay.base.iter().all(Option::is_some) {
        halfplane_rows(problem, &mut ineq, lay, h);
    }
    (eq, ineq)
}

/// `normal . pos >= offset` on every Bernstein coefficient of the segment's position.
fn halfplane_rows(problem: &Problem, ineq: &mut Rows, lay: &Layout, h: f64) {
    let bern: [Vec<Template>; 2] = std::array::from_fn(|a| {
        let rows = Quantity::Position.bernstein(&problem.planes[a], h);
        rows.iter().map(|r| Template::new(r, h)).collect()
    });
    for hp in &problem.halfplanes {
        for (tx, ty) in bern[0].iter().zip(&bern[1]) {
            let x = lay.cols(0, hp.segment, tx, -hp.normal[0], h);
            let y = lay.cols(1, hp.segment, ty, -hp.normal[1], h);
            ineq.push(x.chain(y), -hp.offset);
        }
    }
}

/// `d (objective) / d h` of the program at the primal-dual point `(x, z)` by the envelope
/// theorem: the derivative of the Lagrangian `q . x + z . (A(h) x - b(h))` with `x` and `z`
/// held, by central differences of the rows (the row scaling's own derivative drops out by
/// complementary slackness). Exact at a nondegenerate optimum; the search only uses it to aim.
pub(crate) fn objective_slope(
    problem: &Problem,
    lay: &Layout,
    h: f64,
    map_rows: bool,
    x: &[f64],
    z: &[f64],
) -> f64 {
    let delta = 1e-6 * h;
    let lagrangian = |h: f64| {
        let (eq, ineq) = rows(problem, lay, h, map_rows);
        let r = eq.residuals(x).into_iter().chain(ineq.residuals(x));
        r.zip(z).map(|(r, z)| r * z).sum::<f64>()
    };
    (lagrangian(h + delta) - lagrangian(h - delta)) / (2.0 * delta)
}

/// `P` (upper triangle) of the objective `sum_k h snap_k^2` over the program's axes, divided by
/// its largest entry.
pub(crate) fn snap_energy(problem: &Problem, lay: &Layout, h: f64) -> CscMatrix<f64> {
    let snap = Template::unit(4, h);
    let mut entries: std::collections::BTreeMap<(usize, usize), f64> = Default::default();
    for a in (0..2).filter(|&a| lay.base[a].is_some()) {
        for k in 0..problem.segments {
            for (i, u) in lay.cols(a, k, &snap, 1.0, h) {
                for (j, v) in lay.cols(a, k, &snap, 1.0, h) {
                    if i <= j {
                        *entries.entry((i, j)).or_default() += h * u * v;
                    }
                }
            }
        }
    }
    let norm = entries.values().fold(0.0f64, |m, v| m.max(v.abs()));
    let (rows, cols): (Vec<usize>, Vec<usize>) = entries.keys().copied().unzip();
    let vals = entries.values().map(|v| v / norm).collect();
    CscMatrix::new_from_triplets(lay.n_var, lay.n_var, rows, cols, vals)
}

/// Knot states and snaps of axis `a` from the solution vector.
pub(crate) fn extract(
    problem: &Problem,
    lay: &Layout,
    x: &[f64],
    a: usize,
    h: f64,
) -> AxisSolution {
    let n = problem.segments;
    let units: [Template; LOCAL] = std::array::from_fn(|j| Template::unit(j, h));
    let e: Vec<f64> = (0..n + 3).map(|j| lay.scale_e * x[lay.e(a, j)]).collect();
    let c0 = lay.scale_c[a] * x[lay.c(a, 0)];
    let positions: Vec<f64> = if lay.chain {
        (0..=n).map(|k| lay.scale_c[a] * x[lay.c(a, k)]).collect()
    } else {
        std::iter::once(c0)
            .chain(e.iter().scan(c0, |c, e| {
                *c += h * e;
                Some(*c)
            }))
            .take(n + 1)
            .collect()
    };
    let value = |k: usize, j: usize| {
        let c = positions[k];
        let end = (k + 4).min(e.len());
        units[j].apply(c, &e[k..end])
    };
    AxisSolution {
        knots: (0..=n).map(|k| std::array::from_fn(|j| value(k, j))).collect(),
        snap: (0..n).map(|k| value(k, 4)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting sort builds the matrix clarabel's own triplet constructor builds, repeated
    /// entries summed, empty columns included.
    #[test]
    fn csc_from_row_major_matches_clarabels_triplets() {
        let (m, n) = (5, 6);
        let triplets =
            [(0, 3, 1.0), (0, 0, 2.0), (1, 5, -1.0), (1, 3, 4.0), (1, 3, 0.5), (3, 0, 7.0)];
        let (rows, cols, vals): (Vec<usize>, Vec<usize>, Vec<f64>) = (
            triplets.iter().map(|t| t.0).collect(),
            triplets.iter().map(|t| t.1).collect(),
            triplets.iter().map(|t| t.2).collect(),
        );
        let ours = csc_from_row_major(m, n, &rows, &cols, &vals);
        let theirs = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
        assert_eq!(ours, theirs);
        assert_eq!(ours.nzval.len(), 5);
    }
}
