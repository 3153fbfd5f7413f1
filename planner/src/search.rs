//! The minimum horizon of Eq. 94 with a certificate, and Algorithm 1's loop over `N`.
//!
//! For a fixed grid the feasible horizons form (in practice) an interval `[T*, inf)`. The search
//! evaluates the margin program ([`Mode::Margin`]): its optimum `s(T)` is positive exactly when
//! the horizon `T` is infeasible, and `ln(1 + s)` is close to linear in `ln T` (speed scales as
//! `1/T`, tilt as `1/T^2`). Each margin solve also gives `d s / d ln T` from its duals (the
//! envelope theorem, the `slope` of [`Outcome::Solved`]), so the search takes Newton steps on
//! `ln(1 + s)` over `ln T`, safeguarded inside the bracket of horizons known feasible and
//! infeasible. It starts from [`time_estimate`] (or the caller's guess if larger); one step from
//! there usually lands within a few `1e-5` of the root. These aiming solves run to looser
//! tolerances ([`Mode::Aim`]), and one counts in the bracket only if its margin is clearly
//! signed: the decisions that the result rests on are the full-precision solves below.
//!
//! Once a step is short, the search tries the horizon `T* = root (1 + tol / 4)` with two
//! independent solves run in parallel: the smoothing program ([`Mode::Smooth`], the constraints
//! with the squared snap minimised) at `T*`, whose `Solved` status proves `T*` feasible and whose
//! solution is the trajectory, and the feasibility program at `T* (1 - tol)`, whose
//! `PrimalInfeasible` status is the certificate that no trajectory on this grid is more than
//! `tol` faster. If the smoothing program is infeasible, or the one below is feasible, the
//! search goes on from there. If the feasibility solve ends without a definitive status, the
//! margin program at the same horizon is solved and its positive dual objective (a lower bound
//! on `s`) is the certificate, recorded with [`SolveRecord::fallback_from`]; if the smoothing
//! solve does, the margin program at `T*` supplies a feasible trajectory instead.
//!
//! Without obstacles the axes decouple ([`Problem::decoupled`]): each program contains one axis.
//! The axis with the larger [`time_estimate`] is searched and certified, and every axis is
//! smoothed at its `T*` in the same parallel round (an axis that rests or mirrors another needs
//! no solve, [`Problem::derived_axis`]); if another axis is infeasible there, it is the binding
//! axis and is searched and certified in turn. The certificate is the binding axis's
//! infeasibility, which makes the joint problem infeasible.

use crate::flat_chain::PlaneConsts;
use crate::lp::{
    AIM_TOLERANCE, Axes, AxisBoundary, AxisSolution, Mode, Outcome, Problem, SolverFailure,
};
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
    /// Which axes the program contained: `"x"`, `"y"` or `"xy"`. A one-axis program leaves out
    /// the obstacle half-planes (they couple the axes), so it is a relaxation of the problem:
    /// its infeasibility proves the problem's.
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
    /// Grid step `T* / N` \[s\].
    pub step_s: f64,
    /// Flat variables of the x and y axes at `T*`.
    pub axes: [AxisSolution; 2],
    /// The optimality certificate; `None` from a search run with [`Proof::Skipped`].
    pub certificate: Option<Certificate>,
}

impl Found {
    /// The certificate of a search run with [`Proof::Certified`].
    pub fn proof(&self) -> &Certificate {
        self.certificate.as_ref().expect("a search run with Proof::Certified has a certificate")
    }
}

/// Whether a search proves its horizon minimal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Proof {
    /// The horizon `tol` shorter is certified infeasible ([`Certificate`]).
    Certified,
    /// No certificate solve: the horizon is feasible and aimed within `tol / 4` above the
    /// minimum by the margin's Newton steps, but not proven minimal. For the intermediate
    /// rounds of [`crate::corridor`], whose results only seed the next round.
    Skipped,
}

/// Solves (margin, smoothing and certificate) allowed per search.
const MAX_SOLVES: usize = 60;

/// Newton steps longer than this in `ln T` are followed by another margin solve before a horizon
/// is tried: one step from about 5 % away lands within `1e-4`.
const TRUST: f64 = 0.05;

fn axes_name(axes: Axes) -> String {
    match axes {
        Axes::Both => "xy".into(),
        Axes::One(0) => "x".into(),
        Axes::One(_) => "y".into(),
    }
}

/// The non-minimum-phase tilt transitions' cost \[s\]: building up the tilt takes a third
/// derivative of the flat output that moves the ball back by `c p'''`, which the speed limit
/// bounds, so each of a move's four transitions takes about `tau = c g_eff phi_max / v_max` at
/// half the acceleration: `2 tau` in all.
fn transitions(k: &PlaneConsts, v_max: f64, phi_max: f64) -> f64 {
    2.0 * k.c * k.g_eff * phi_max / v_max
}

/// What a long move from rest to rest takes beyond its distance over `v_max` \[s\]: accelerating
/// and braking at `g_eff phi_max` (the flat model at full tilt) and the tilt transitions.
pub fn rest_to_rest_allowance(k: &PlaneConsts, v_max: f64, phi_max: f64) -> f64 {
    v_max / (k.g_eff * phi_max) + transitions(k, v_max, phi_max)
}

/// An estimate of the minimum horizon of one axis \[s\]: the minimum time of a double integrator
/// with `|v| <= v_max` and `|a| <= g_eff phi_max` between the boundary states, plus the tilt
/// transitions; zero when the axis stays at rest. Only a starting point: the search is exact.
fn axis_estimate(problem: &Problem, a: usize) -> f64 {
    let (start, end) = (problem.start[a], problem.end[a]);
    if start == end && start.vel == 0.0 {
        return 0.0;
    }
    let k = &problem.planes[a];
    let (v_max, a_max) = (problem.v_max, k.g_eff * problem.phi_max);
    double_integrator_time(start, end, v_max, a_max) + transitions(k, v_max, problem.phi_max)
}

/// Minimum time of `x'' = u`, `|u| <= a_max`, `|x'| <= v_max` between two boundary states
/// (accelerate, cruise, brake); a move so short that it must overshoot and come back gets the
/// time its velocity change alone takes.
fn double_integrator_time(start: AxisBoundary, end: AxisBoundary, v_max: f64, a_max: f64) -> f64 {
    let flip = if end.pos < start.pos { -1.0 } else { 1.0 };
    let (d, v0, v1) = (flip * (end.pos - start.pos), flip * start.vel, flip * end.vel);
    // Peak speed of accelerating then braking over exactly d.
    let peak = (a_max * d + (v0 * v0 + v1 * v1) / 2.0).max(0.0).sqrt();
    if peak < v0.max(v1) {
        return (v0 - v1).abs() / a_max;
    }
    if peak <= v_max {
        return (2.0 * peak - v0 - v1) / a_max;
    }
    let ramps = (2.0 * v_max * v_max - v0 * v0 - v1 * v1) / (2.0 * a_max);
    (2.0 * v_max - v0 - v1) / a_max + (d - ramps) / v_max
}

/// An estimate of the minimum horizon of `problem` ignoring obstacles and map bounds \[s\], and
/// the axis that needs longest (x on a tie).
pub fn time_estimate(problem: &Problem) -> (f64, usize) {
    let [x, y] = [0, 1].map(|a| axis_estimate(problem, a));
    if y > x { (y, 1) } else { (x, 0) }
}

/// One margin evaluation.
struct Eval {
    horizon: f64,
    margin: f64,
    slope: Option<f64>,
}

/// An aiming solve's margin decides its horizon only beyond this distance from zero: ten times
/// the aiming tolerance it is solved to ([`AIM_TOLERANCE`]).
const AIM_VERDICT: f64 = 10.0 * AIM_TOLERANCE;

impl Eval {
    /// Feasible (`true`) or infeasible (`false`), when the margin is clear of [`AIM_VERDICT`].
    fn verdict(&self) -> Option<bool> {
        (self.margin.abs() > AIM_VERDICT).then_some(self.margin < 0.0)
    }

    /// The root of the tangent of `ln(1 + s)` over `ln T`, if the slope is usable.
    fn newton_root(&self) -> Option<f64> {
        let one_plus = (1.0 + self.margin).max(1e-12);
        let slope = self.slope? / one_plus;
        let root = self.horizon * (-one_plus.ln() / slope).exp();
        (slope < 0.0 && root.is_finite() && root > 0.0).then_some(root)
    }
}

/// Horizons known infeasible (`lo`) and feasible (`hi`) for the binding program.
#[derive(Clone, Copy)]
struct Bracket {
    lo: f64,
    hi: f64,
}

impl Bracket {
    fn new() -> Self {
        Self { lo: 0.0, hi: f64::INFINITY }
    }

    fn record(&mut self, horizon: f64, feasible: bool) {
        if feasible {
            self.hi = self.hi.min(horizon);
        } else {
            self.lo = self.lo.max(horizon);
        }
    }

    /// Where to look after `e`: its Newton root if that lies inside the bracket, else the
    /// bracket's geometric middle, else a step out of a one-sided bracket.
    fn aim(&self, e: &Eval) -> f64 {
        match e.newton_root() {
            Some(root) if root > self.lo && root < self.hi => root,
            _ if self.hi.is_finite() && self.lo > 0.0 => (self.lo * self.hi).sqrt(),
            _ if self.hi.is_finite() => self.hi * 0.9,
            _ => self.lo * 1.5,
        }
    }
}

/// What one parallel round at a horizon showed.
enum Attempt {
    /// Every axis feasible there and the horizon `tol` shorter certified infeasible.
    Done(Found),
    /// This program is infeasible at the horizon.
    Infeasible(Axes),
    /// The horizon `tol` shorter is feasible: the minimum lies lower.
    TooSlow,
}

/// Solves of one problem, counted.
struct Evaluator<'a> {
    problem: &'a Problem,
    solves: usize,
}

impl Evaluator<'_> {
    fn solve(&mut self, horizon: f64, mode: Mode, axes: Axes) -> Result<Outcome, SearchError> {
        self.solves += 1;
        Ok(self.problem.solve(horizon, mode, axes)?)
    }

    fn position_infeasible(&self, horizon: f64) -> SearchError {
        SearchError::PositionInfeasible { horizon_s: horizon, segments: self.problem.segments }
    }

    /// The margin at `horizon`, solved to aim ([`Mode::Aim`]).
    fn margin(&mut self, horizon: f64, axes: Axes) -> Result<Eval, SearchError> {
        match self.solve(horizon, Mode::Aim, axes)? {
            Outcome::Solved { margin, slope, .. } => Ok(Eval { horizon, margin, slope }),
            Outcome::Infeasible => Err(self.position_infeasible(horizon)),
        }
    }

    /// The record proving `horizon` infeasible, or `None` if it is feasible. Clarabel's
    /// `PrimalInfeasible` on the feasibility program is the certificate; if that solve ends
    /// without a definitive status, the margin program is solved instead and a positive dual
    /// bound certifies infeasibility.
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
            Outcome::Infeasible => Err(self.position_infeasible(horizon)),
        }
    }

    /// The trajectory of a smoothing solve of `program` at `candidate`, or `None` if the program
    /// is infeasible there. A smoothing solve without an answer falls back to a feasible margin
    /// solution at the same horizon, noted in `feasible`.
    fn smoothed(
        &mut self,
        candidate: f64,
        program: Axes,
        outcome: Result<Outcome, SolverFailure>,
        feasible: &mut SolveRecord,
    ) -> Result<Option<[Option<AxisSolution>; 2]>, SearchError> {
        match outcome {
            Ok(Outcome::Solved { axes, .. }) => Ok(Some(axes)),
            Ok(Outcome::Infeasible) => Ok(None),
            Err(failure) => match self.solve(candidate, Mode::Margin, program)? {
                Outcome::Solved { axes, margin, .. } if margin <= 0.0 => {
                    feasible.mode = Mode::Margin;
                    feasible.margin = Some(feasible.margin.map_or(margin, |m| m.max(margin)));
                    feasible.fallback_from = Some(format!("{} (smoothing)", failure.status));
                    Ok(Some(axes))
                }
                Outcome::Solved { .. } => Ok(None),
                Outcome::Infeasible => Err(self.position_infeasible(candidate)),
            },
        }
    }

    /// Smooths every program of `finals` at `candidate` and certifies `binding` at
    /// `candidate (1 - tol)`, all in parallel; an axis in none of `finals` follows from them
    /// ([`Problem::derived_axis`]).
    fn attempt(
        &mut self,
        candidate: f64,
        binding: Axes,
        finals: &[Axes],
        tol: f64,
        proof: Proof,
    ) -> Result<Attempt, SearchError> {
        let problem = self.problem;
        let (smoothed, cert) = std::thread::scope(|scope| {
            let handles: Vec<_> = finals
                .iter()
                .map(|&f| scope.spawn(move || problem.solve(candidate, Mode::Smooth, f)))
                .collect();
            let cert = match proof {
                Proof::Certified => self.certify(candidate * (1.0 - tol), binding).map(Some),
                Proof::Skipped => Ok(None),
            };
            let smoothed: Vec<_> = handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                .collect();
            (smoothed, cert)
        });
        self.solves += finals.len();
        let mut axes: [Option<AxisSolution>; 2] = [None, None];
        let mut feasible = SolveRecord {
            horizon_s: candidate,
            mode: Mode::Smooth,
            status: "Solved".into(),
            axes: "xy".into(),
            margin: None,
            dual_bound: None,
            fallback_from: None,
        };
        for (&program, outcome) in finals.iter().zip(smoothed) {
            let Some(solution) = self.smoothed(candidate, program, outcome, &mut feasible)? else {
                return Ok(Attempt::Infeasible(program));
            };
            for (slot, s) in axes.iter_mut().zip(solution) {
                if s.is_some() {
                    *slot = s;
                }
            }
        }
        // An axis in no final program follows from a solved one, or is solved now if the
        // trajectory it follows leaves the map.
        for b in 0..2 {
            if axes[b].is_some() {
                continue;
            }
            if let Some(sol) = problem.derived_axis(b, &axes, candidate) {
                axes[b] = Some(sol);
                continue;
            }
            let program = Axes::One(b);
            self.solves += 1;
            let outcome = problem.solve(candidate, Mode::Smooth, program);
            let Some(solution) = self.smoothed(candidate, program, outcome, &mut feasible)? else {
                return Ok(Attempt::Infeasible(program));
            };
            axes[b] = solution[b].clone();
        }
        let step_s = candidate / problem.segments as f64;
        let certificate = match cert? {
            None => None,
            Some(None) => return Ok(Attempt::TooSlow),
            Some(Some(infeasible)) => Some(Certificate {
                horizon_s: candidate,
                tolerance: tol,
                segments: problem.segments,
                step_s,
                feasible,
                infeasible,
                solves: self.solves,
            }),
        };
        let axes = axes.map(|a| a.expect("every axis is in one final program"));
        Ok(Attempt::Done(Found { horizon: candidate, step_s, axes, certificate }))
    }
}

/// How a search treats the obstacle half-planes of its problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HalfPlanes {
    /// Every program contains them.
    Imposed,
    /// The problem without them (which decouples the axes) is searched first. It is a
    /// relaxation, so its certificate of infeasibility holds for the problem; if its trajectory
    /// keeps every half-plane ([`Problem::keeps_halfplanes`]) it is feasible for the problem
    /// too, hence the problem's smoothest minimum-time trajectory. Otherwise the problem is
    /// searched with them, from the relaxation's horizon. Pays off when the half-planes are a
    /// safety net rather than the shape of the path (Algorithm 2's straight segments).
    Lazy,
}

/// Minimum horizon of `problem` on its grid (certified unless `proof` skips it) with the
/// smoothest trajectory there, starting the search at `guess` seconds or at [`time_estimate`],
/// whichever is larger.
pub fn min_time(
    problem: &Problem,
    guess: f64,
    tol: f64,
    halfplanes: HalfPlanes,
    proof: Proof,
) -> Result<Found, SearchError> {
    if halfplanes == HalfPlanes::Imposed || problem.decoupled() {
        return search(problem, guess, tol, proof);
    }
    let relaxed = Problem { halfplanes: Vec::new(), ..problem.clone() };
    let found = search(&relaxed, guess, tol, proof)?;
    if problem.keeps_halfplanes(&found.axes, found.horizon) {
        return Ok(found);
    }
    let mut imposed = search(problem, found.horizon, tol, proof)?;
    if let (Some(outer), Some(relaxed)) = (&mut imposed.certificate, &found.certificate) {
        outer.solves += relaxed.solves;
    }
    Ok(imposed)
}

/// [`min_time`] with every constraint of `problem` in every program.
fn search(problem: &Problem, guess: f64, tol: f64, proof: Proof) -> Result<Found, SearchError> {
    let (estimate, slowest) = time_estimate(problem);
    let moving: Vec<Axes> = (0..2).filter(|&a| !problem.derivable(a)).map(Axes::One).collect();
    let finals: &[Axes] = match (problem.decoupled(), moving.is_empty()) {
        (true, false) => &moving,
        (true, true) => &[Axes::One(0), Axes::One(1)],
        (false, _) => &[Axes::Both],
    };
    let mut binding = if problem.decoupled() { Axes::One(slowest) } else { Axes::Both };
    let mut ev = Evaluator { problem, solves: 0 };
    let mut bracket = Bracket::new();
    let mut next = guess.max(estimate);
    while ev.solves < MAX_SOLVES {
        let e = ev.margin(next, binding)?;
        if let Some(feasible) = e.verdict() {
            bracket.record(e.horizon, feasible);
        }
        let root = bracket.aim(&e);
        if (root / e.horizon).ln().abs() > TRUST {
            next = root;
            continue;
        }
        let candidate = (root * (1.0 + tol / 4.0)).min(bracket.hi);
        match ev.attempt(candidate, binding, finals, tol, proof)? {
            Attempt::Done(found) => return Ok(found),
            Attempt::Infeasible(program) if program == binding => {
                bracket.record(candidate, false);
                next = candidate;
            }
            // Another axis needs longer: it binds.
            Attempt::Infeasible(program) => {
                binding = program;
                bracket = Bracket::new();
                next = candidate;
            }
            Attempt::TooSlow => {
                next = candidate * (1.0 - tol);
                bracket.record(next, true);
            }
        }
    }
    Err(SearchError::NotConverged(MAX_SOLVES))
}

/// Algorithm 1: solve on `n0` segments, and while the step `T* / N` exceeds `max_step` raise `N`
/// to `ceil(T* / max_step)` and solve again (the paper increments `N` by one; jumping straight to
/// the count the last `T*` needs is the same loop with fewer solves).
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
        let found = min_time(&problem, guess, tol, HalfPlanes::Imposed, Proof::Certified)?;
        if found.horizon / n as f64 <= max_step {
            return Ok(found);
        }
        n = ((found.horizon / max_step).ceil() as usize).max(n + 1);
        guess = found.horizon;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(pos: f64, vel: f64) -> AxisBoundary {
        AxisBoundary { pos, vel }
    }

    #[test]
    fn double_integrator_times() {
        // Trapezoid: 5 m at 0.3 m/s with 1 m/s^2 ramps.
        let t = double_integrator_time(at(0.0, 0.0), at(5.0, 0.0), 0.3, 1.0);
        assert!((t - (5.0 / 0.3 + 0.3)).abs() < 1e-12, "{t}");
        // Triangle: 1 m with 1 m/s^2 and no speed limit reached takes 2 s; backwards the same.
        for d in [1.0, -1.0] {
            let t = double_integrator_time(at(0.0, 0.0), at(d, 0.0), 10.0, 1.0);
            assert!((t - 2.0).abs() < 1e-12, "{t}");
        }
        // Already cruising at the speed limit: distance over speed.
        let t = double_integrator_time(at(0.0, 0.3), at(3.0, 0.3), 0.3, 1.0);
        assert!((t - 10.0).abs() < 1e-12, "{t}");
        // Too fast to stop within 1 mm: the velocity change alone.
        let t = double_integrator_time(at(0.0, 0.3), at(0.001, 0.0), 0.3, 1.0);
        assert!((t - 0.3).abs() < 1e-12, "{t}");
    }
}
