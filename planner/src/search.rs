//! The minimum horizon of Eq. 94 with a certificate, and Algorithm 1's loop over `N`.
//!
//! For a fixed grid the feasible horizons form (in practice) an interval `[T*, inf)`. The search
//! evaluates the margin program ([`Mode::Margin`]): its optimum `s(T)` is positive exactly when
//! the horizon `T` is infeasible, and `ln(1 + s)` is close to linear in `ln T` (speed scales as
//! `1/T`, tilt as `1/T^2`), so a secant in log-log coordinates lands within the tolerance in a
//! handful of solves. It stops at a horizon `T*` whose margin solution is feasible (`s <= 0`),
//! then asks clarabel for the feasibility program at `T* (1 - tol)`: a `PrimalInfeasible`
//! status there is the certificate that no trajectory on this grid is more than `tol` faster. If
//! clarabel solves it instead, that horizon becomes the new `T*` and the search goes on. So close
//! to the boundary the feasibility solve can stall on coupled obstacle problems; then the margin
//! program at the same horizon is solved and its positive dual objective (a lower bound on `s`)
//! is the certificate, recorded with [`SolveRecord::fallback_from`].
//!
//! Without obstacles the axes decouple ([`Problem::decoupled`]): each program contains one axis.
//! The axis with the larger displacement is searched and certified first, then the other is
//! solved at that `T*`; if it is infeasible there, it is the binding axis and is searched and
//! certified in turn. The certificate is the binding axis's infeasibility, which makes the joint
//! problem infeasible. After the search, [`smoothed`] picks the smoothest trajectory at `T*`.

use crate::lp::{Axes, AxisSolution, Mode, Outcome, Problem, SolverFailure};
use serde::Serialize;

/// One clarabel solve that the certificate rests on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolveRecord {
    /// Horizon of the solve \[s\].
    pub horizon_s: f64,
    /// Which program.
    pub mode: Mode,
    /// Clarabel's status (`Solved` or `PrimalInfeasible`).
    pub status: String,
    /// Which axes the program contained: `"x"`, `"y"` or `"xy"`.
    pub axes: String,
    /// The margin `s` of a margin solve (`<= 0`: every limit holds).
    pub margin: Option<f64>,
    /// Clarabel's dual objective of a margin solve: a lower bound on `s` (weak duality), so a
    /// positive value proves the limits cannot all hold.
    pub dual_bound: Option<f64>,
    /// Set when this margin solve certifies infeasibility because the feasibility solve ended
    /// without a definitive status: that status.
    pub fallback_from: Option<String>,
}

/// What proves the horizon optimal to the tolerance on the grid used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// The minimum horizon found `T*` \[s\].
    pub horizon_s: f64,
    /// Relative tolerance: `T* (1 - tolerance)` is certified infeasible.
    pub tolerance: f64,
    /// Number of grid segments `N`.
    pub segments: usize,
    /// Grid step `T* / N` \[s\].
    pub step_s: f64,
    /// The solve at `T*` whose solution is the trajectory (the smoothing solve, or the margin
    /// solve if smoothing did not end `Solved`).
    pub feasible: SolveRecord,
    /// The solve proving `T* (1 - tolerance)` infeasible.
    pub infeasible: SolveRecord,
    /// Total clarabel solves of the search, the certificate included.
    pub solves: usize,
}

/// Why the search failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// A clarabel status other than solved or certified infeasible.
    #[error(transparent)]
    Solver(#[from] SolverFailure),
    /// The position constraints (boundary states, map, obstacle half-planes) admit no trajectory
    /// at any speed: the margin program itself is infeasible.
    #[error(
        "no trajectory satisfies the boundary states and position constraints at T = {horizon_s} s \
         (N = {segments}) however fast it may move"
    )]
    PositionInfeasible {
        /// Horizon tried \[s\].
        horizon_s: f64,
        /// Grid segments.
        segments: usize,
    },
    /// Neither the feasibility program nor the margin program gave a definitive answer at the
    /// certificate's horizon.
    #[error(
        "no certificate at T = {horizon_s} s: the feasibility solve ended with {status} and the \
         margin solve's dual bound {dual_bound} is not positive (margin {margin})"
    )]
    Inconclusive {
        /// Horizon \[s\].
        horizon_s: f64,
        /// Status of the feasibility solve.
        status: String,
        /// Margin found.
        margin: f64,
        /// Dual bound found.
        dual_bound: f64,
    },
    /// The search did not meet the tolerance within its evaluation budget.
    #[error("the horizon search did not converge within {0} solves")]
    NotConverged(usize),
}

/// The minimum horizon, its trajectory variables and the certificate.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// `T*` \[s\].
    pub horizon: f64,
    /// Flat variables of the x and y axes at `T*`.
    pub axes: [AxisSolution; 2],
    /// The optimality certificate.
    pub certificate: Certificate,
}

const MAX_SOLVES: usize = 60;

fn axes_name(axes: Axes) -> String {
    match axes {
        Axes::Both => "xy".into(),
        Axes::One(0) => "x".into(),
        Axes::One(_) => "y".into(),
    }
}

/// Margin evaluations of one problem, counting solves.
struct Evaluator<'a> {
    problem: &'a Problem,
    solves: usize,
}

/// One margin evaluation of one program.
struct Eval {
    horizon: f64,
    margin: f64,
    axes: [Option<AxisSolution>; 2],
}

impl Eval {
    fn feasible(&self) -> bool {
        self.margin <= 0.0
    }

    /// `(ln T, ln(1 + s))`, the coordinates in which the margin is nearly linear.
    fn log_point(&self) -> (f64, f64) {
        (self.horizon.ln(), (1.0 + self.margin).max(1e-12).ln())
    }
}

impl Evaluator<'_> {
    fn solve(&mut self, horizon: f64, mode: Mode, axes: Axes) -> Result<Outcome, SearchError> {
        self.solves += 1;
        Ok(self.problem.solve(horizon, mode, axes)?)
    }

    fn margin(&mut self, horizon: f64, axes: Axes) -> Result<Eval, SearchError> {
        match self.solve(horizon, Mode::Margin, axes)? {
            Outcome::Solved { axes, margin, .. } => Ok(Eval { horizon, margin, axes }),
            Outcome::Infeasible => Err(SearchError::PositionInfeasible {
                horizon_s: horizon,
                segments: self.problem.segments,
            }),
        }
    }

    /// The record proving `horizon` infeasible, or `None` if it is feasible. Clarabel's
    /// `PrimalInfeasible` on the feasibility program is the certificate; if that solve ends
    /// without a definitive status (it can stall so close to the boundary), the margin program
    /// is solved instead and a positive dual bound certifies infeasibility.
    fn certify(&mut self, horizon: f64, axes: Axes) -> Result<Option<SolveRecord>, SearchError> {
        let record = |mode, status: &str| SolveRecord {
            horizon_s: horizon,
            mode,
            status: status.into(),
            axes: axes_name(axes),
            margin: None,
            dual_bound: None,
            fallback_from: None,
        };
        let failure = match self.solve(horizon, Mode::Feasibility, axes) {
            Ok(Outcome::Infeasible) => {
                return Ok(Some(record(Mode::Feasibility, "PrimalInfeasible")));
            }
            Ok(Outcome::Solved { .. }) => return Ok(None),
            Err(SearchError::Solver(failure)) => failure,
            Err(other) => return Err(other),
        };
        match self.solve(horizon, Mode::Margin, axes)? {
            Outcome::Solved { margin, dual_bound, .. } if dual_bound > 0.0 => {
                Ok(Some(SolveRecord {
                    margin: Some(margin),
                    dual_bound: Some(dual_bound),
                    fallback_from: Some(failure.status),
                    ..record(Mode::Margin, "Solved")
                }))
            }
            Outcome::Solved { margin, .. } if margin <= 0.0 => Ok(None),
            Outcome::Solved { margin, dual_bound, .. } => Err(SearchError::Inconclusive {
                horizon_s: horizon,
                status: failure.status,
                margin,
                dual_bound,
            }),
            Outcome::Infeasible => Err(SearchError::PositionInfeasible {
                horizon_s: horizon,
                segments: self.problem.segments,
            }),
        }
    }

    /// Certified minimum horizon of one program (both axes, or one of decoupled axes): the
    /// feasible evaluation at `T*` and the record proving `T* (1 - tol)` infeasible.
    fn search(
        &mut self,
        axes: Axes,
        guess: f64,
        tol: f64,
    ) -> Result<(Eval, SolveRecord), SearchError> {
        let mut best: Option<Eval> = None; // smallest feasible horizon
        let mut below: Option<Eval> = None; // largest infeasible horizon
        let mut last: Option<(f64, f64)> = None;
        let mut horizon = guess;
        while self.solves < MAX_SOLVES {
            let e = self.margin(horizon, axes)?;
            let point = e.log_point();
            let previous = last.replace(point);
            if e.feasible() {
                if best.as_ref().is_none_or(|b| e.horizon < b.horizon) {
                    best = Some(e);
                }
            } else if below.as_ref().is_none_or(|b| e.horizon > b.horizon) {
                below = Some(e);
            }
            // Secant through the bracket when there is one, else through the last two points.
            let root = match (&best, &below) {
                (Some(f), Some(i)) => estimate_root(f.log_point(), Some(i.log_point())),
                _ => estimate_root(point, previous),
            };
            if let Some(f) = &best {
                let close = below.as_ref().is_some_and(|i| i.horizon >= f.horizon * (1.0 - tol))
                    || root >= f.horizon * (1.0 - tol / 2.0);
                if close {
                    let cert = f.horizon * (1.0 - tol);
                    match self.certify(cert, axes)? {
                        Some(record) => return Ok((best.expect("checked"), record)),
                        // Feasible below T*: go on from there.
                        None => {
                            horizon = cert;
                            continue;
                        }
                    }
                }
            }
            // Aim just past the estimated root, on the feasible side, inside the bracket.
            let lo = below.as_ref().map_or(0.0, |i| i.horizon);
            let hi = best.as_ref().map_or(f64::INFINITY, |f| f.horizon);
            let next = root * (1.0 + tol / 4.0);
            horizon = if next.is_finite() && next > lo && next < hi {
                next
            } else if hi.is_finite() && lo > 0.0 {
                (lo * hi).sqrt()
            } else if hi.is_finite() {
                hi * 0.9
            } else {
                lo * 1.5
            };
        }
        Err(SearchError::NotConverged(MAX_SOLVES))
    }
}

/// Root of the line through two log points, or the slope -1 step from one.
fn estimate_root(a: (f64, f64), b: Option<(f64, f64)>) -> f64 {
    match b {
        Some(b) if (b.0 - a.0).abs() > 1e-12 && (b.1 - a.1).abs() > 1e-15 => {
            let slope = (b.1 - a.1) / (b.0 - a.0);
            if slope < 0.0 { (a.0 - a.1 / slope).exp() } else { (a.0 + a.1).exp() }
        }
        _ => (a.0 + a.1).exp(),
    }
}

/// Minimum horizon of `problem` on its grid, starting the search at `guess` seconds.
pub fn min_time(problem: &Problem, guess: f64, tol: f64) -> Result<Found, SearchError> {
    let mut ev = Evaluator { problem, solves: 0 };
    if !problem.decoupled() {
        let (f, cert) = ev.search(Axes::Both, guess, tol)?;
        let [x, y] = f.axes;
        let axes = [x.expect("x solved"), y.expect("y solved")];
        return Ok(certified(f.horizon, f.margin, axes, cert, tol, problem, ev.solves));
    }
    // Decoupled: certify the axis with the larger displacement, then check the other axis at
    // its T*; if the other one is infeasible there, it is the binding axis: certify it instead.
    let (start, end) = (problem.start.map(|b| b.pos), problem.end.map(|b| b.pos));
    let mut dominant = usize::from((end[1] - start[1]).abs() > (end[0] - start[0]).abs());
    let mut guess = guess;
    while ev.solves < MAX_SOLVES {
        let (mut f, cert) = ev.search(Axes::One(dominant), guess, tol)?;
        let other = 1 - dominant;
        let mut o = ev.margin(f.horizon, Axes::One(other))?;
        if o.feasible() {
            let mut axes = [f.axes[0].take(), f.axes[1].take()];
            axes[other] = o.axes[other].take();
            let axes = axes.map(|a| a.expect("both axes solved"));
            let margin = f.margin.max(o.margin);
            return Ok(certified(f.horizon, margin, axes, cert, tol, problem, ev.solves));
        }
        guess = f.horizon * (1.0 + o.margin);
        dominant = other;
    }
    Err(SearchError::NotConverged(MAX_SOLVES))
}

fn certified(
    horizon: f64,
    margin: f64,
    axes: [AxisSolution; 2],
    infeasible: SolveRecord,
    tol: f64,
    problem: &Problem,
    solves: usize,
) -> Found {
    let certificate = Certificate {
        horizon_s: horizon,
        tolerance: tol,
        segments: problem.segments,
        step_s: horizon / problem.segments as f64,
        feasible: SolveRecord {
            horizon_s: horizon,
            mode: Mode::Margin,
            status: "Solved".into(),
            axes: "xy".into(),
            margin: Some(margin),
            dual_bound: None,
            fallback_from: None,
        },
        infeasible,
        solves,
    };
    Found { horizon, axes, certificate }
}

/// The smoothest trajectory at the certified horizon: the feasibility constraints with the
/// squared snap minimised ([`Mode::Smooth`]). Time-optimal trajectories are not unique (an axis
/// with slack can move in many ways), and the margin solve returns an arbitrary one. If the
/// smoothing solve does not end `Solved`, the margin solution (feasible, verified) is kept and
/// the certificate records why.
pub fn smoothed(problem: &Problem, found: Found) -> Result<Found, SearchError> {
    let programs: &[Axes] =
        if problem.decoupled() { &[Axes::One(0), Axes::One(1)] } else { &[Axes::Both] };
    let mut axes = found.axes.clone();
    let mut certificate = found.certificate.clone();
    for &program in programs {
        certificate.solves += 1;
        let sol = match problem.solve(found.horizon, Mode::Smooth, program) {
            Ok(Outcome::Solved { axes, .. }) => axes,
            Ok(Outcome::Infeasible) => {
                certificate.feasible.fallback_from = Some("PrimalInfeasible (smoothing)".into());
                return Ok(Found { certificate, ..found });
            }
            Err(failure) => {
                certificate.feasible.fallback_from =
                    Some(format!("{} (smoothing)", failure.status));
                return Ok(Found { certificate, ..found });
            }
        };
        for (a, s) in sol.into_iter().enumerate() {
            if let Some(s) = s {
                axes[a] = s;
            }
        }
    }
    certificate.feasible.mode = Mode::Smooth;
    certificate.feasible.margin = None;
    Ok(Found { horizon: found.horizon, axes, certificate })
}

/// Algorithm 1: solve on `n0` segments, and while the step `T* / N` exceeds `max_step` raise `N`
/// to `ceil(T* / max_step)` and solve again (the paper increments `N` by one; jumping straight to
/// the count the last `T*` needs is the same loop with fewer solves). The result is smoothed
/// ([`smoothed`]).
pub fn algorithm1(
    build: impl Fn(usize) -> Problem,
    n0: usize,
    max_step: f64,
    guess: f64,
    tol: f64,
) -> Result<Found, SearchError> {
    let mut n = n0;
    let mut guess = guess;
    loop {
        let problem = build(n);
        let found = min_time(&problem, guess, tol)?;
        if found.horizon / n as f64 <= max_step {
            return smoothed(&problem, found);
        }
        n = ((found.horizon / max_step).ceil() as usize).max(n + 1);
        guess = found.horizon;
    }
}
