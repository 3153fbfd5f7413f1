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
//! The rows, their layout and scaling are built in the private `assembly` module. Clarabel runs
//! without iterative refinement of its KKT solves: on these programs refinement costs about half
//! of every solve and, close to the feasibility boundary, keeps the infeasibility detection from
//! converging within [`MAX_ITERATIONS`]; without it every solve here ends `Solved` or
//! `PrimalInfeasible` in 10 to 35 iterations. The statuses are clarabel's own residual and
//! certificate tests either way. Clarabel's equilibration is off as well: the rows come
//! normalised and the columns scaled from `assembly`, and on these programs its rescaling
//! changed no status and no iteration count while costing about 8 % of each solve.

use crate::assembly::{Layout, extract, objective_slope, rows, snap_energy, stack};
use crate::flat_chain::{PlaneConsts, Quantity};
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
    /// The margin program solved to looser tolerances ([`AIM_TOLERANCE`]), only to aim the
    /// horizon search: its margin is accurate to about that tolerance, which places the
    /// horizon to about a third of it, well inside the search's `tol / 4`. Never a certificate.
    Aim,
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
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
        /// [`Mode::Margin`] and [`Mode::Aim`]: `d margin / d ln T` from the duals (envelope
        /// theorem), with which the search aims Newton steps; `None` in the other modes.
        slope: Option<f64>,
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

/// Duality gap and residual tolerance of [`Mode::Aim`] (clarabel's defaults, used by the other
/// modes, are `1e-8`): two to three interior-point iterations fewer per aiming solve.
pub const AIM_TOLERANCE: f64 = 1e-5;

/// Duality gap tolerance of [`Mode::Smooth`]: its residuals are held to `1e-8` like every
/// program's, so its `Solved` still proves the horizon feasible, but the snap energy that
/// ranks the feasible trajectories need not be minimal to more than this (relative).
pub const SMOOTH_GAP: f64 = 1e-6;

impl Mode {
    /// Whether the program has the margin column `s`.
    pub fn has_margin(self) -> bool {
        matches!(self, Mode::Margin | Mode::Aim)
    }
}

/// Interior-point iterations allowed per solve: a well-posed solve here takes 10 to 30, and a
/// solve that stalls near the feasibility boundary should fail fast (see [`crate::search`]).
pub const MAX_ITERATIONS: u32 = 80;

impl Problem {
    /// Whether the axes decouple (no half-plane couples them).
    pub fn decoupled(&self) -> bool {
        self.halfplanes.is_empty()
    }

    /// Whether axis `b`'s one-axis programs need no solve of their own ([`Problem::derived_axis`]):
    /// without half-planes, an axis that rests in place, or one whose program is another axis's
    /// up to a translation and a reflection (the same plane constants, the same displacement and
    /// boundary velocities up to sign: a diagonal move of a symmetric robot).
    pub fn derivable(&self, b: usize) -> bool {
        self.decoupled() && (self.rests(b) || self.mirror_source(b).is_some())
    }

    /// Axis `b`'s smoothest trajectory at `horizon` without a solve, if it is
    /// [`derivable`](Problem::derivable), the source axis is in `solved` and the result stays
    /// inside the map (which the source's program did not see).
    ///
    /// A resting axis stays put: feasible at every horizon with zero snap energy, the minimum of
    /// [`Mode::Smooth`] and its only minimiser (zero snap leaves one cubic, and rest at both ends
    /// makes it constant). A mirrored axis is the source's solution reflected and translated:
    /// reflection and translation map the source's feasible set onto its own and keep the snap
    /// energy, so they map the unique smoothest solution onto its smoothest solution.
    pub fn derived_axis(
        &self,
        b: usize,
        solved: &[Option<AxisSolution>; 2],
        horizon: f64,
    ) -> Option<AxisSolution> {
        if !self.decoupled() {
            return None;
        }
        let start = self.start[b].pos;
        let sol = if self.rests(b) {
            AxisSolution {
                knots: vec![[start, 0.0, 0.0, 0.0]; self.segments + 1],
                snap: vec![0.0; self.segments],
            }
        } else {
            let (a, sign) = self.mirror_source(b)?;
            let source = solved[a].as_ref()?;
            let origin = self.start[a].pos;
            AxisSolution {
                knots: source
                    .knots
                    .iter()
                    .map(|z| {
                        [start + sign * (z[0] - origin), sign * z[1], sign * z[2], sign * z[3]]
                    })
                    .collect(),
                snap: source.snap.iter().map(|u| sign * u).collect(),
            }
        };
        self.axis_within_map(b, &sol, horizon).then_some(sol)
    }

    fn rests(&self, b: usize) -> bool {
        let (start, end) = (self.start[b], self.end[b]);
        start.vel == 0.0 && end.vel == 0.0 && start.pos == end.pos
    }

    /// A lower axis `a` and sign whose program is axis `b`'s reflected by the sign.
    fn mirror_source(&self, b: usize) -> Option<(usize, f64)> {
        let same_plane = |a: usize| {
            let (ka, kb) = (&self.planes[a], &self.planes[b]);
            ka.c == kb.c && ka.g_eff == kb.g_eff
        };
        let displacement = |a: usize| self.end[a].pos - self.start[a].pos;
        (0..b).filter(|&a| same_plane(a)).find_map(|a| {
            [1.0, -1.0].into_iter().find_map(|sign| {
                let mirrored = displacement(b) == sign * displacement(a)
                    && self.start[b].vel == sign * self.start[a].vel
                    && self.end[b].vel == sign * self.end[a].vel;
                mirrored.then_some((a, sign))
            })
        })
    }

    /// The columns of a program; positions between the boundary knots are needed by map rows
    /// and by half-planes.
    fn layout(&self, axes: Axes, mode: Mode, map_rows: bool) -> Layout {
        let halfplanes = axes == Axes::Both && !self.halfplanes.is_empty();
        Layout::new(self, |a| axes.contains(a), mode, map_rows || halfplanes)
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

    /// The Bernstein coefficients of the position of `sol`'s axis `a` on each segment of a
    /// grid of `horizon` seconds: the position lies in their hull during the segment.
    fn position_coefficients<'s>(
        &self,
        a: usize,
        sol: &'s AxisSolution,
        horizon: f64,
    ) -> impl Iterator<Item = Vec<f64>> + 's {
        let bern = Quantity::Position.bernstein(&self.planes[a], horizon / self.segments as f64);
        (0..self.segments).map(move |k| {
            let z = sol.knots[k];
            let local = [z[0], z[1], z[2], z[3], sol.snap[k]];
            bern.iter().map(|row| row.iter().zip(&local).map(|(r, l)| r * l).sum()).collect()
        })
    }

    /// Whether every Bernstein coefficient of the position stays inside the map bounds.
    fn within_map(&self, sol: &[Option<AxisSolution>; 2], horizon: f64) -> bool {
        sol.iter()
            .enumerate()
            .all(|(a, s)| s.as_ref().is_none_or(|s| self.axis_within_map(a, s, horizon)))
    }

    /// Whether every Bernstein coefficient of axis `a`'s position stays inside its map bounds.
    fn axis_within_map(&self, a: usize, sol: &AxisSolution, horizon: f64) -> bool {
        let [lo, hi] = self.bounds[a];
        self.position_coefficients(a, sol, horizon)
            .all(|coefs| coefs.iter().all(|v| (lo..=hi).contains(v)))
    }

    /// Whether the trajectory `sol` of both axes at `horizon` keeps every half-plane on every
    /// Bernstein coefficient of its segment, as the half-plane rows demand.
    pub fn keeps_halfplanes(&self, sol: &[AxisSolution; 2], horizon: f64) -> bool {
        let [x, y]: [Vec<Vec<f64>>; 2] =
            std::array::from_fn(|a| self.position_coefficients(a, &sol[a], horizon).collect());
        self.halfplanes.iter().all(|hp| {
            let (xs, ys) = (&x[hp.segment], &y[hp.segment]);
            xs.iter().zip(ys).all(|(px, py)| hp.normal[0] * px + hp.normal[1] * py >= hp.offset)
        })
    }

    fn solve_with(
        &self,
        horizon: f64,
        mode: Mode,
        axes: Axes,
        map_rows: bool,
    ) -> Result<Outcome, SolverFailure> {
        let lay = self.layout(axes, mode, map_rows);
        let h = horizon / self.segments as f64;
        let (eq, ineq) = rows(self, &lay, h, map_rows);
        let (a_mat, rhs, m_eq) = stack(eq, ineq, lay.n_var);
        let m = rhs.len();
        let p_mat = if mode == Mode::Smooth {
            snap_energy(self, &lay, h)
        } else {
            CscMatrix::zeros((lay.n_var, lay.n_var))
        };
        let mut q = vec![0.0; lay.n_var];
        if let Some(s) = lay.margin {
            q[s] = 1.0;
        }
        let cones = [ZeroConeT(m_eq), NonnegativeConeT(m - m_eq)];
        let mut settings = DefaultSettingsBuilder::default();
        settings.verbose(false).max_iter(MAX_ITERATIONS).iterative_refinement_enable(false);
        settings.equilibrate_enable(false);
        if mode == Mode::Smooth {
            settings.tol_gap_abs(SMOOTH_GAP).tol_gap_rel(SMOOTH_GAP);
        }
        if mode == Mode::Aim {
            settings.tol_gap_abs(AIM_TOLERANCE).tol_gap_rel(AIM_TOLERANCE);
            settings.tol_feas(AIM_TOLERANCE).tol_ktratio(10.0 * AIM_TOLERANCE);
        }
        let settings = settings.build().expect("clarabel's settings are valid");
        let failure =
            |status: String| SolverFailure { status, mode, horizon, segments: self.segments };
        let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &rhs, &cones, settings)
            .map_err(|e| failure(format!("a setup error ({e})")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => {
                let x = &solver.solution.x;
                let sol = std::array::from_fn(|a| {
                    lay.base[a].is_some().then(|| extract(self, &lay, x, a, h))
                });
                let margin = lay.margin.map_or(0.0, |s| x[s]);
                let slope = lay
                    .margin
                    .map(|_| h * objective_slope(self, &lay, h, map_rows, x, &solver.solution.z));
                Ok(Outcome::Solved {
                    axes: sol,
                    margin,
                    dual_bound: solver.solution.obj_val_dual,
                    slope,
                })
            }
            SolverStatus::PrimalInfeasible => Ok(Outcome::Infeasible),
            other => Err(failure(format!("{other:?}"))),
        }
    }
}
