//! The fixed-time problem of Eq. 94 as one sparse convex program solved by clarabel.
//!
//! For a fixed horizon `T` (so a fixed step `h = T / N`) every constraint is linear in the flat
//! variables. Each axis is a uniform quartic B-spline with `N + 4` control points
//! ([`crate::flat_chain::control_point_map`]), which is Eq. 93 discretised exactly with
//! piecewise-constant snap. Constraints: boundary states, `|tilt| <= phi_max` and
//! `|v| <= v_max` per axis, map bounds and separating half-planes of obstacles. All bounds are
//! imposed on Bernstein coefficients ([`crate::flat_chain::Quantity::bernstein`]), so they hold
//! at every instant of the closed-form trajectory, not only at the knots.
//!
//! Three programs share the constraint rows:
//! - [`Mode::Feasibility`]: the constraints as stated; clarabel either solves it or certifies it
//!   primal infeasible.
//! - [`Mode::Margin`]: tilt and speed limits scaled by `1 + s` with `s` free, minimising `s`. It
//!   is always feasible, and `s <= 0` exactly when the feasibility problem is; its value steers
//!   the search over `T` in [`crate::search`], and a solution with `s <= 0` is itself feasible.
//! - [`Mode::Smooth`]: the constraints as stated, minimising the squared snap; used once at the
//!   certified horizon to pick the smoothest of the time-optimal trajectories.
//!
//! Map bounds are added lazily: the program is first solved without them (a relaxation, so an
//! infeasibility certificate or a margin bound carries over); only if the solution leaves the map
//! is it solved again with them. Without obstacles the axes decouple and can be solved one at a
//! time ([`Axes::One`]).
//!
//! Variables and scaling: per axis the velocity-level control points `e_j = (c_{j+1} - c_j) / h`
//! (divided by `v_max`) and the position control points `c_j` (divided by the map size), tied by
//! the sparse chain `c_{j+1} = c_j + h e_j`. Speed and tilt rows then involve only neighbouring
//! `e` and have right-hand sides of order `1e-2..1`, whereas over the positions alone they would
//! be third differences with right-hand sides near `1e-5`, below what the solver's tolerances
//! resolve. Every row is divided by its largest coefficient.

use crate::flat_chain::{LOCAL, PlaneConsts, Quantity, control_point_map};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};

/// Position and velocity of one axis at a boundary; tilt and tilt rate are zero there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisBoundary {
    /// Position \[m\].
    pub pos: f64,
    /// Velocity \[m/s\].
    pub vel: f64,
}

/// A separating half-plane `normal . (x, y) >= offset` that the position must satisfy during one
/// segment (the whole segment, via its Bernstein coefficients).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentHalfPlane {
    /// Segment index in `0..N`.
    pub segment: usize,
    /// Unit normal pointing away from the obstacle.
    pub normal: [f64; 2],
    /// The obstacle's support in `normal` plus the footprint radius \[m\].
    pub offset: f64,
}

/// Everything of Eq. 94 except the horizon: both axes on one grid of `segments` steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Constants of the xz plane (x axis) and the yz plane (y axis).
    pub planes: [PlaneConsts; 2],
    /// Number of segments `N` of the shared grid.
    pub segments: usize,
    /// Start state per axis.
    pub start: [AxisBoundary; 2],
    /// End state per axis.
    pub end: [AxisBoundary; 2],
    /// Tilt bound `phi_max` \[rad\].
    pub phi_max: f64,
    /// Speed bound per axis `v_max` \[m/s\].
    pub v_max: f64,
    /// Position bounds per axis `[lo, hi]` \[m\].
    pub bounds: [[f64; 2]; 2],
    /// Obstacle half-planes, each applying to one segment; they couple the axes.
    pub halfplanes: Vec<SegmentHalfPlane>,
}

/// Which program to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    /// The constraints as stated.
    Feasibility,
    /// Tilt and speed limits scaled by `1 + s`, minimising `s`.
    Margin,
    /// The constraints as stated, minimising the integral of the squared snap (a quadratic
    /// program): among the trajectories arriving at a feasible horizon, the one with the
    /// smoothest feedforward torque.
    Smooth,
}

/// Which axes one program contains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axes {
    /// Both axes (required when half-planes couple them).
    Both,
    /// Only axis `0` (x) or `1` (y): valid when the problem has no half-planes.
    One(usize),
}

impl Axes {
    fn contains(self, a: usize) -> bool {
        match self {
            Axes::Both => true,
            Axes::One(b) => a == b,
        }
    }
}

/// The flat variables of one axis: knot states `[p, p', p'', p''']` (`N + 1`) and snaps (`N`).
#[derive(Clone, Debug, PartialEq)]
pub struct AxisSolution {
    /// Knot states in physical units.
    pub knots: Vec<[f64; 4]>,
    /// Snap on each segment \[m/s^4\].
    pub snap: Vec<f64>,
}

/// The outcome of one program.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Solved: the variables of the axes the program contained and the minimised margin
    /// (`0` in [`Mode::Feasibility`]).
    Solved {
        /// x axis then y axis; `None` for an axis the program did not contain.
        axes: [Option<AxisSolution>; 2],
        /// The minimised margin `s`.
        margin: f64,
        /// Clarabel's dual objective: a lower bound on the margin by weak duality.
        dual_bound: f64,
    },
    /// Clarabel certified the problem primal infeasible.
    Infeasible,
}

/// A clarabel status that is neither solved nor a certificate of infeasibility.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("clarabel returned {status} for the {mode:?} problem at T = {horizon} s (N = {segments})")]
pub struct SolverFailure {
    /// Clarabel's status.
    pub status: String,
    /// Which program.
    pub mode: Mode,
    /// The horizon tried \[s\].
    pub horizon: f64,
    /// The number of segments.
    pub segments: usize,
}

/// Interior-point iterations allowed per solve: a well-posed solve here takes 10 to 30, and a
/// solve that stalls near the feasibility boundary should fail fast (see [`crate::search`]).
pub const MAX_ITERATIONS: u32 = 80;

/// Rows of `A x + s = b` with `s` in a cone, collected before assembly.
#[derive(Default)]
struct Rows {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    rhs: Vec<f64>,
}

impl Rows {
    /// Appends the row `coeffs . x (op) rhs` divided by its largest coefficient, so that every
    /// row has entries of order one whatever the step (derivative rows carry `1 / h^j`);
    /// zero coefficients are dropped.
    fn push(&mut self, coeffs: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        let coeffs: Vec<(usize, f64)> = coeffs.into_iter().filter(|(_, v)| *v != 0.0).collect();
        let norm = coeffs.iter().map(|(_, v)| v.abs()).fold(0.0, f64::max);
        let norm = if norm > 0.0 { norm } else { 1.0 };
        let r = self.rhs.len();
        for (c, v) in coeffs {
            self.rows.push(r);
            self.cols.push(c);
            self.vals.push(v / norm);
        }
        self.rhs.push(rhs / norm);
    }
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

    fn apply(&self, c: f64, e: &[f64]) -> f64 {
        self.c * c + self.e.iter().zip(e).map(|(a, b)| a * b).sum::<f64>()
    }
}

/// Columns and scaling of one program. Per axis: velocity control points `e_0..e_{N+2}`
/// (scaled by `v_max`), then position control points `c_0..c_{N+3}` (scaled by the map size).
struct Layout {
    segments: usize,
    /// First column of each axis, if the program contains it.
    base: [Option<usize>; 2],
    /// Physical size of one unit of `e` (`v_max`) and of `c` (map size) per axis.
    scale_e: f64,
    scale_c: [f64; 2],
    /// The margin column in [`Mode::Margin`].
    margin: Option<usize>,
    n_var: usize,
}

impl Layout {
    fn e(&self, a: usize, j: usize) -> usize {
        self.base[a].expect("axis in program") + j
    }

    fn c(&self, a: usize, j: usize) -> usize {
        self.base[a].expect("axis in program") + self.segments + 3 + j
    }

    /// Columns and scaled coefficients of a template on segment (or knot) `k` of axis `a`;
    /// velocity points past the last one only ever carry zero coefficients.
    fn cols(&self, a: usize, k: usize, t: &Template, factor: f64) -> Vec<(usize, f64)> {
        let mut out = vec![(self.c(a, k), factor * t.c * self.scale_c[a])];
        for (l, v) in t.e.iter().enumerate() {
            if k + l < self.segments + 3 {
                out.push((self.e(a, k + l), factor * v * self.scale_e));
            }
        }
        out
    }
}

impl Problem {
    /// Whether the axes decouple (no half-plane couples them).
    pub fn decoupled(&self) -> bool {
        self.halfplanes.is_empty()
    }

    fn per_axis(&self) -> usize {
        2 * self.segments + 7
    }

    fn layout(&self, axes: Axes, mode: Mode) -> Layout {
        let mut base = [None; 2];
        let mut n_var = 0;
        for (a, b) in base.iter_mut().enumerate() {
            if axes.contains(a) {
                *b = Some(n_var);
                n_var += self.per_axis();
            }
        }
        let margin = (mode == Mode::Margin).then_some(n_var);
        n_var += usize::from(margin.is_some());
        let scale_c = self.bounds.map(|[lo, hi]| (hi - lo).max(1.0));
        Layout { segments: self.segments, base, scale_e: self.v_max, scale_c, margin, n_var }
    }

    /// Solves the program at horizon `horizon` (seconds) over the given axes, adding the map
    /// bounds only if the solution without them leaves the map.
    pub fn solve(&self, horizon: f64, mode: Mode, axes: Axes) -> Result<Outcome, SolverFailure> {
        assert!(
            axes == Axes::Both || self.decoupled(),
            "half-planes couple the axes: solve both together"
        );
        let relaxed = self.solve_with(horizon, mode, axes, false)?;
        match &relaxed {
            Outcome::Solved { axes: sol, .. } if !self.within_map(sol, horizon) => {
                self.solve_with(horizon, mode, axes, true)
            }
            _ => Ok(relaxed),
        }
    }

    /// Whether every Bernstein coefficient of the position stays inside the map bounds.
    fn within_map(&self, sol: &[Option<AxisSolution>; 2], horizon: f64) -> bool {
        let h = horizon / self.segments as f64;
        sol.iter().enumerate().all(|(a, s)| {
            let Some(s) = s else { return true };
            let bern = Quantity::Position.bernstein(&self.planes[a], h);
            let [lo, hi] = self.bounds[a];
            (0..self.segments).all(|k| {
                let z = s.knots[k];
                let local = [z[0], z[1], z[2], z[3], s.snap[k]];
                bern.iter().all(|row| {
                    let v: f64 = row.iter().zip(&local).map(|(r, l)| r * l).sum();
                    (lo..=hi).contains(&v)
                })
            })
        })
    }

    fn solve_with(
        &self,
        horizon: f64,
        mode: Mode,
        axes: Axes,
        map_rows: bool,
    ) -> Result<Outcome, SolverFailure> {
        let lay = self.layout(axes, mode);
        let h = horizon / self.segments as f64;
        let (eq, ineq) = self.rows(&lay, h, map_rows);
        let m_eq = eq.rhs.len();
        let m = m_eq + ineq.rhs.len();
        let mut rows = eq.rows;
        rows.extend(ineq.rows.iter().map(|r| r + m_eq));
        let mut cols = eq.cols;
        cols.extend(ineq.cols);
        let mut vals = eq.vals;
        vals.extend(ineq.vals);
        let mut rhs = eq.rhs;
        rhs.extend(ineq.rhs);
        let a_mat = CscMatrix::new_from_triplets(m, lay.n_var, rows, cols, vals);
        let p_mat = if mode == Mode::Smooth {
            self.snap_energy(&lay, h)
        } else {
            CscMatrix::zeros((lay.n_var, lay.n_var))
        };
        let mut q = vec![0.0; lay.n_var];
        if let Some(s) = lay.margin {
            q[s] = 1.0;
        }
        let cones = [ZeroConeT(m_eq), NonnegativeConeT(m - m_eq)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(MAX_ITERATIONS)
            .build()
            .expect("clarabel's default settings are valid");
        let failure =
            |status: String| SolverFailure { status, mode, horizon, segments: self.segments };
        let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &rhs, &cones, settings)
            .map_err(|e| failure(format!("a setup error ({e})")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => {
                let x = &solver.solution.x;
                let sol = std::array::from_fn(|a| {
                    lay.base[a].is_some().then(|| self.extract(&lay, x, a, h))
                });
                let margin = lay.margin.map_or(0.0, |s| x[s]);
                Ok(Outcome::Solved { axes: sol, margin, dual_bound: solver.solution.obj_val_dual })
            }
            SolverStatus::PrimalInfeasible => Ok(Outcome::Infeasible),
            other => Err(failure(format!("{other:?}"))),
        }
    }

    /// `P` (upper triangle) of the objective `sum_k h snap_k^2` over the program's axes,
    /// divided by its largest entry.
    fn snap_energy(&self, lay: &Layout, h: f64) -> CscMatrix<f64> {
        let mut unit = [0.0; LOCAL];
        unit[4] = 1.0;
        let snap = Template::new(&unit, h);
        let mut entries: std::collections::BTreeMap<(usize, usize), f64> = Default::default();
        for a in (0..2).filter(|&a| lay.base[a].is_some()) {
            for k in 0..self.segments {
                let cols = lay.cols(a, k, &snap, 1.0);
                for &(i, u) in &cols {
                    for &(j, v) in &cols {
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
    fn extract(&self, lay: &Layout, x: &[f64], a: usize, h: f64) -> AxisSolution {
        let n = self.segments;
        let unit = |j: usize| {
            let mut u = [0.0; LOCAL];
            u[j] = 1.0;
            Template::new(&u, h)
        };
        let units: [Template; LOCAL] = std::array::from_fn(unit);
        let e: Vec<f64> = (0..n + 3).map(|j| lay.scale_e * x[lay.e(a, j)]).collect();
        let value = |k: usize, j: usize| {
            let c = lay.scale_c[a] * x[lay.c(a, k)];
            let end = (k + 4).min(e.len());
            units[j].apply(c, &e[k..end])
        };
        AxisSolution {
            knots: (0..=n).map(|k| std::array::from_fn(|j| value(k, j))).collect(),
            snap: (0..n).map(|k| value(k, 4)).collect(),
        }
    }

    /// Equality rows (position chain and boundary states) and inequality rows (the rest).
    fn rows(&self, lay: &Layout, h: f64, map_rows: bool) -> (Rows, Rows) {
        let mut eq = Rows::default();
        let mut ineq = Rows::default();
        let n = self.segments;
        for a in 0..2 {
            if lay.base[a].is_none() {
                continue;
            }
            let k = &self.planes[a];
            // Position chain c_{j+1} = c_j + h e_j.
            for j in 0..n + 3 {
                let sc = lay.scale_c[a];
                eq.push(
                    [(lay.c(a, j + 1), sc), (lay.c(a, j), -sc), (lay.e(a, j), -h * lay.scale_e)],
                    0.0,
                );
            }
            // Boundary states: position and velocity given, tilt and tilt rate zero.
            for (knot, b) in [(0, self.start[a]), (n, self.end[a])] {
                for (j, v) in [b.pos, b.vel, 0.0, 0.0].into_iter().enumerate() {
                    let mut unit = [0.0; LOCAL];
                    unit[j] = 1.0;
                    eq.push(lay.cols(a, knot, &Template::new(&unit, h), 1.0), v);
                }
            }
            let [lo, hi] = self.bounds[a];
            let mut limits = vec![
                (Quantity::Tilt, -self.phi_max, self.phi_max, lay.margin),
                (Quantity::Velocity, -self.v_max, self.v_max, lay.margin),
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
                        let coeffs = lay.cols(a, seg, t, 1.0);
                        for (sign, rhs) in [(1.0, hi), (-1.0, -lo)] {
                            // With a margin s the (symmetric) limit becomes (1 + s) times itself.
                            let extra = margin.map(|s| (s, -rhs));
                            ineq.push(coeffs.iter().map(|&(c, v)| (c, sign * v)).chain(extra), rhs);
                        }
                    }
                }
            }
        }
        if lay.base.iter().all(Option::is_some) {
            self.halfplane_rows(&mut ineq, lay, h);
        }
        (eq, ineq)
    }

    /// `normal . pos >= offset` on every Bernstein coefficient of the segment's position.
    fn halfplane_rows(&self, ineq: &mut Rows, lay: &Layout, h: f64) {
        let bern: [Vec<Template>; 2] = std::array::from_fn(|a| {
            let rows = Quantity::Position.bernstein(&self.planes[a], h);
            rows.iter().map(|r| Template::new(r, h)).collect()
        });
        for hp in &self.halfplanes {
            for (tx, ty) in bern[0].iter().zip(&bern[1]) {
                let mut coeffs = lay.cols(0, hp.segment, tx, -hp.normal[0]);
                coeffs.extend(lay.cols(1, hp.segment, ty, -hp.normal[1]));
                ineq.push(coeffs, -hp.offset);
            }
        }
    }
}
