//! Online replanning around moving obstacles (`[planner] replan = true`): a receding-horizon
//! version of the flat time-optimal program (Eq. 93-94 on a short horizon).
//!
//! Every `1 / replan_rate_hz` seconds of simulated time (a *cycle*, a whole number of control
//! periods) one convex program is solved over the next `replan_horizon_s` seconds, on a grid
//! whose step is the cycle itself: the same chain of four integrators with piecewise-constant
//! snap as the static plan ([`crate::flat_chain`], Eq. 93 under zero-order hold), the same
//! Bernstein bounds on tilt (Eq. 91) and speed, the map, and separating half-planes:
//!
//! - the start knot is the reference's own state `[p, p', p'', p''']` at the cycle's start, so
//!   the reference stays continuous up to the jerk whatever the solution;
//! - the end knot is at rest (zero velocity, tilt and tilt rate): every solution is a way to
//!   stop, which is the fallback when a later program is infeasible;
//! - static obstacles: one half-plane per segment and nearby polygon, separating the previous
//!   solution's segment from the polygon ([`crate::geometry::separating_halfplane`]), kept at
//!   the footprint radius plus the tracking margin, like the corridor's;
//! - movers: predicted at constant velocity from their state at the cycle's start, with a radius
//!   growing by [`MOVER_GROWTH_M_PER_S`] per second of prediction, one half-plane per segment
//!   through the predicted centre, normal towards the previous solution there (across the
//!   mover's path when the robot is ahead of it); relaxed by a slack per mover and segment with an exact
//!   penalty, so a person walking into a robot that cannot stop in time costs violation, not
//!   the whole program;
//! - objective: the squared distance of every knot's position (Eq. 90) from the static plan's
//!   route at the same progress (the route's time closest to the current position, moving
//!   forward only) plus a small snap energy.
//!
//! When the programs have been infeasible for [`STALL_S`] in a row, or the progress along the
//! route has stalled that long with a person standing near (in the gap the route takes), the
//! route is rebuilt
//! around the movers where they stand ([`crate::reroute`]) and tracked from then on. A stall
//! behind a person walking by is waited out: the route is free again once they have passed.
//!
//! Only the first segment of each solution is executed. An infeasible (or failed) program keeps
//! the previous solution in force: its next segment is executed, so the reference brakes to rest
//! along it. The outputs depend on the cycle index only (no wall clock), so every process that
//! runs the planner stage computes the same reference bit for bit.

use crate::assembly::{Rows, stack};
use crate::config::{MapBounds, PlannerConfig};
use crate::flat_chain::{LOCAL, PlaneConsts, Quantity, evaluate, factorial};
use crate::geometry::{ConvexPolygon, Point, separating_halfplane};
use crate::movers::MoverSpec;
use crate::reroute::{REBUILD_EVERY_S, RebuildSpace, Route};
use crate::trajectory::{Trajectory, TrajectorySample};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use std::time::{Duration, Instant};

/// How fast a mover's predicted disc grows with the prediction time \[m/s\]: its velocity may
/// change while it is predicted to keep it.
pub const MOVER_GROWTH_M_PER_S: f64 = 0.1;

/// Weight of the snap energy `h sum snap^2` against the squared tracking error of the knots.
const SNAP_WEIGHT: f64 = 1e-4;

/// Cost of a metre of a mover's slack: a mover's rows are relaxed only when no solution keeps
/// them (a person who starts walking towards a robot that cannot stop in time), and then by as
/// little as the robot can manage (an exact penalty: far above the tracking cost's slopes).
const SLACK_WEIGHT: f64 = 1e3;

/// Slack above which a cycle counts as relaxed \[m\] (the solver's tolerance is far below).
const RELAXED_M: f64 = 1e-6;

/// Interior-point iterations allowed per cycle.
const MAX_ITERATIONS: u32 = 100;

/// How far ahead of the current progress the route is searched for the closest point \[s\].
const PROGRESS_WINDOW_S: f64 = 1.0;

/// Steps of that search \[s\].
const PROGRESS_STEP_S: f64 = 0.02;

/// How long the progress may stay within [`STALL_ADVANCE_S`] of where it was, short of the
/// route's end, before the route counts as blocked and is rebuilt \[s\].
pub const STALL_S: f64 = 2.0;

/// Advance of the progress that ends a stall \[s of route\].
const STALL_ADVANCE_S: f64 = 0.2;

/// A mover slower than this stands \[m/s\].
const STANDING_M_PER_S: f64 = 0.05;

/// How near a standing mover's disc must be to the reference to block a stalled route \[m\].
const BLOCKING_M: f64 = 1.0;

/// Variables of one axis of a knot: `[p, p', p'', p''']`.
const KNOT: usize = 4;

/// The outcome of one cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleOutcome {
    /// The program was solved; its first segment is executed.
    Solved,
    /// The program was infeasible or failed: the previous solution's next segment is executed.
    Fallback,
}

/// Counts over the cycles run so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReplanCounts {
    /// Cycles run.
    pub cycles: u64,
    /// Cycles whose program was infeasible or failed.
    pub fallbacks: u64,
    /// Cycles solved only with a mover's rows relaxed (by more than 1 um).
    pub relaxed: u64,
    /// Routes rebuilt around the movers ([`crate::reroute`]).
    pub rebuilds: u64,
    /// Rebuilds that found no route (the route in force was kept).
    pub rebuild_failures: u64,
}

/// One solution over the horizon: knot states and snaps per axis.
#[derive(Clone, Debug, PartialEq)]
struct Solution {
    knots: Vec<[[f64; KNOT]; 2]>,
    snaps: Vec<[f64; 2]>,
    /// The largest slack of a mover's rows \[m\].
    relaxed_m: f64,
}

/// A half-plane `normal . pos >= offset` of one segment; a mover's may be relaxed by its slack.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    normal: Point,
    offset: f64,
    /// The mover whose slack relaxes the row; `None` for a static obstacle's (a hard row).
    mover: Option<usize>,
}

/// The normal of a mover's half-plane, for the robot at `away` from the mover's predicted centre
/// and the mover moving at `velocity`: pointing from the centre to the robot when the robot is
/// beside or behind the mover, and sideways (across the mover's path, to the robot's side) when
/// it is ahead of it by less than `closing` (the distance the mover closes over the horizon,
/// its radius included); then also how far ahead \[m\]. A robot ahead of a person walking
/// towards it cannot stay ahead of them and stop (every solution ends at rest), but it can step
/// out of their path.
fn separating_normal(away: Point, velocity: Point, closing: f64) -> (Point, Option<f64>) {
    let unit = |v: Point| {
        let n = v[0].hypot(v[1]);
        (n > 1e-9).then(|| [v[0] / n, v[1] / n])
    };
    let Some(ahead) = unit(velocity) else {
        return (unit(away).unwrap_or([1.0, 0.0]), None);
    };
    let across = [-ahead[1], ahead[0]];
    let along = away[0] * ahead[0] + away[1] * ahead[1];
    if along <= 0.0 || along >= closing {
        return (unit(away).unwrap_or(across), None);
    }
    let side = unit([away[0] - along * ahead[0], away[1] - along * ahead[1]]).unwrap_or(across);
    (side, Some(along))
}

/// The receding-horizon planner of a run.
#[derive(Clone, Debug)]
pub struct Replanner {
    planes: [PlaneConsts; 2],
    route: Route,
    /// What a rebuild of the route plans in.
    rebuild: RebuildSpace,
    /// The cycle of the newest rebuild.
    rebuilt_at: Option<usize>,
    /// The cycle and progress a stall is measured from.
    stall_mark: (usize, f64),
    /// Infeasible cycles in a row.
    infeasible_run: usize,
    polygons: Vec<ConvexPolygon>,
    clearance: f64,
    /// The footprint radius \[m\].
    footprint: f64,
    movers: Vec<MoverSpec>,
    map: MapBounds,
    mover_clearance: f64,
    bounds: [[f64; 2]; 2],
    phi_max: f64,
    v_max: f64,
    /// Control steps per cycle.
    steps_per_cycle: u64,
    /// The cycle (grid step) \[s\].
    step_s: f64,
    /// Segments of the horizon.
    segments: usize,
    /// Executed segments: start knot and snap per axis.
    executed: Vec<([[f64; KNOT]; 2], [f64; 2])>,
    /// The state the next cycle starts from.
    state: [[f64; KNOT]; 2],
    /// The solution in force and the cycles since it was solved.
    in_force: Option<(Solution, usize)>,
    /// Progress along the route \[s of the static plan\].
    progress_s: f64,
    counts: ReplanCounts,
    last_solve: Duration,
    /// `P` of every cycle's objective ([`Self::hessian`]).
    hessian: CscMatrix<f64>,
    /// `q` of the newest cycle's objective ([`Self::slope`]), rewritten in place.
    q: Vec<f64>,
}

/// Why replanning cannot be set up.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReplanError {
    /// The cycle is not a whole number of control periods.
    #[error(
        "planner.replan_rate_hz = {rate} Hz is not a whole number of control periods of {period} s"
    )]
    Rate {
        /// The rate asked for \[Hz\].
        rate: f64,
        /// The control period \[s\].
        period: f64,
    },
}

impl Replanner {
    /// The replanner of `config` tracking the static plan `route`, for a run at
    /// `control_period` seconds.
    pub fn new(
        config: &PlannerConfig,
        route: &Trajectory,
        control_period: f64,
    ) -> Result<Self, ReplanError> {
        let cycle = 1.0 / config.replan_rate_hz;
        let steps = (cycle / control_period).round();
        if steps < 1.0 || ((steps * control_period - cycle) / cycle).abs() > 1e-9 {
            return Err(ReplanError::Rate { rate: config.replan_rate_hz, period: control_period });
        }
        let step_s = steps * control_period;
        let segments = ((config.replan_horizon_s / step_s).round() as usize).max(2);
        let start = route.sample(0.0);
        let planes = *route.planes();
        // The flat state at rest at the start: p = pos, derivatives zero.
        let state = [[start.x, 0.0, 0.0, 0.0], [start.y, 0.0, 0.0, 0.0]];
        let free = config.free_bounds();
        let rebuild =
            RebuildSpace { bounds: free, rrt: config.rrt, goal: config.goal, speed: config.v_max };
        let mut replanner = Self {
            planes,
            route: Route::Plan(route.clone()),
            rebuild,
            rebuilt_at: None,
            stall_mark: (0, 0.0),
            infeasible_run: 0,
            // A validated configuration's obstacles are valid polygons.
            polygons: config.polygons().unwrap_or_default(),
            clearance: config.obstacle_clearance(),
            footprint: config.footprint_radius,
            movers: config.movers.clone(),
            map: config.map,
            mover_clearance: config.obstacle_clearance(),
            bounds: [[free.x_min, free.x_max], [free.y_min, free.y_max]],
            phi_max: config.phi_max,
            v_max: config.v_max,
            steps_per_cycle: steps as u64,
            step_s,
            segments,
            executed: Vec::new(),
            state,
            in_force: None,
            progress_s: 0.0,
            counts: ReplanCounts::default(),
            last_solve: Duration::ZERO,
            hessian: CscMatrix::zeros((0, 0)),
            q: Vec::new(),
        };
        replanner.hessian = replanner.hessian();
        replanner.q = vec![0.0; replanner.variables()];
        Ok(replanner)
    }

    /// Control steps per cycle: cycle `c` starts at step `c * steps_per_cycle()`.
    pub fn steps_per_cycle(&self) -> u64 {
        self.steps_per_cycle
    }

    /// The counts of the cycles run so far.
    pub fn counts(&self) -> ReplanCounts {
        self.counts
    }

    /// Wall time of the newest cycle's solve (for the timing channels; never in the outputs).
    pub fn last_solve(&self) -> Duration {
        self.last_solve
    }

    /// The reference at control step `k` (period `control_period`), running the cycles up to
    /// it first if they have not run yet.
    pub fn at_step(&mut self, k: u64, control_period: f64) -> TrajectorySample {
        self.at_step_timed(k, control_period, |_, _| {})
    }

    /// [`Self::at_step`], calling `solved` with the index and the solve's wall time
    /// ([`Self::last_solve`]) of each cycle it runs, in order (for the timing channels).
    pub fn at_step_timed(
        &mut self,
        k: u64,
        control_period: f64,
        mut solved: impl FnMut(u64, Duration),
    ) -> TrajectorySample {
        let cycle = (k / self.steps_per_cycle) as usize;
        while self.executed.len() <= cycle {
            self.cycle();
            solved(self.executed.len() as u64 - 1, self.last_solve);
        }
        let (knots, snap) = &self.executed[cycle];
        let tau = (k % self.steps_per_cycle) as f64 * control_period;
        let flat = std::array::from_fn(|a| evaluate(&knots[a], snap[a], tau));
        Trajectory::sample_flat(&self.planes, k as f64 * control_period, flat)
    }

    /// Runs the next cycle: solves its program and executes the first segment (or the
    /// previous solution's next one).
    pub fn cycle(&mut self) -> CycleOutcome {
        let t = self.executed.len() as f64 * self.step_s;
        let asked = Instant::now();
        self.progress_s = self.progress();
        let guess = self.guess();
        let solved = self.solve(t, &guess);
        self.counts.cycles += 1;
        self.infeasible_run = if solved.is_none() { self.infeasible_run + 1 } else { 0 };
        let stall_cycles = (STALL_S / self.step_s).round() as usize;
        let blocked =
            self.infeasible_run >= stall_cycles || (self.stalled() && self.standing_near(t));
        let (outcome, snap) = match solved {
            Some(sol) => {
                let snap = sol.snaps[0];
                self.counts.relaxed += u64::from(sol.relaxed_m > RELAXED_M);
                self.in_force = Some((sol, 0));
                (CycleOutcome::Solved, snap)
            }
            None => {
                self.counts.fallbacks += 1;
                let snap = match &mut self.in_force {
                    Some((sol, age)) => {
                        *age += 1;
                        sol.snaps.get(*age).copied().unwrap_or([0.0; 2])
                    }
                    None => [0.0; 2],
                };
                (CycleOutcome::Fallback, snap)
            }
        };
        if blocked {
            self.reroute(t);
        }
        self.last_solve = asked.elapsed();
        let start = self.state;
        self.executed.push((start, snap));
        self.state = std::array::from_fn(|a| {
            let next = evaluate(&start[a], snap[a], self.step_s);
            [next[0], next[1], next[2], next[3]]
        });
        outcome
    }

    /// Whether the progress has stayed within [`STALL_ADVANCE_S`] of its mark for [`STALL_S`]
    /// short of the route's end (then the mark moves to now).
    fn stalled(&mut self) -> bool {
        let cycle = self.executed.len();
        let (since, from) = self.stall_mark;
        let at_end = self.progress_s >= self.route.duration() - STALL_ADVANCE_S;
        if at_end || self.progress_s - from >= STALL_ADVANCE_S {
            self.stall_mark = (cycle, self.progress_s);
            return false;
        }
        let stalled = (cycle - since) as f64 * self.step_s >= STALL_S;
        if stalled {
            self.stall_mark = (cycle, self.progress_s);
        }
        stalled
    }

    /// Whether a mover stands at time `t` within [`BLOCKING_M`] of the reference's footprint.
    fn standing_near(&self, t: f64) -> bool {
        let here = self.current();
        self.movers.iter().any(|m| {
            let s = m.at(t, &self.map);
            let gap = (s.centre[0] - here[0]).hypot(s.centre[1] - here[1]) - m.radius;
            s.velocity[0].hypot(s.velocity[1]) < STANDING_M_PER_S
                && gap - self.footprint < BLOCKING_M
        })
    }

    /// Rebuilds the route around the movers at time `t` from the current position, unless one
    /// was rebuilt within [`REBUILD_EVERY_S`]; tracked from its start on.
    fn reroute(&mut self, t: f64) {
        let cycle = self.executed.len();
        let every = (REBUILD_EVERY_S / self.step_s).round() as usize;
        if self.rebuilt_at.is_some_and(|c| cycle < c + every) {
            return;
        }
        self.rebuilt_at = Some(cycle);
        self.counts.rebuilds += 1;
        let people = self.movers.iter().map(|m| (m.at(t, &self.map).centre, m.radius));
        match self.rebuild.rebuild(&self.polygons, self.clearance, people, self.current()) {
            Some(path) => {
                self.route = Route::Rebuilt(path);
                self.progress_s = 0.0;
                self.stall_mark = (cycle, 0.0);
            }
            None => self.counts.rebuild_failures += 1,
        }
    }

    /// The position (Eq. 90) of axis `a` at a knot state.
    fn position(&self, a: usize, z: &[f64; KNOT]) -> f64 {
        z[0] - self.planes[a].c * z[2]
    }

    /// The current position of the reference.
    fn current(&self) -> Point {
        std::array::from_fn(|a| self.position(a, &self.state[a]))
    }

    /// The route's time closest to the current position, searched forward from the progress
    /// over [`PROGRESS_WINDOW_S`] and only among the route's points seen from the current
    /// position (the segment to them keeps the footprint off every obstacle): a reference
    /// pushed below a partition by a person keeps aiming at the route's side of it, never at
    /// the far side, whose every later point is behind the wall. (A cap on the advance per
    /// cycle would stall the progress where the route's end curls round the goal: its closest
    /// point within a short window stays behind.)
    fn progress(&self) -> f64 {
        let here = self.current();
        let end = self.route.duration();
        let steps = (PROGRESS_WINDOW_S / PROGRESS_STEP_S).round() as usize;
        let mut best = (f64::INFINITY, self.progress_s);
        for i in 0..=steps {
            let s = (self.progress_s + i as f64 * PROGRESS_STEP_S).min(end);
            let p = self.route.at(s);
            let d = (p[0] - here[0]).hypot(p[1] - here[1]);
            if d < best.0 && self.seen(here, p) {
                best = (d, s);
            }
        }
        best.1
    }

    /// Whether the segment from `a` to `b` keeps the footprint off every obstacle.
    fn seen(&self, a: Point, b: Point) -> bool {
        self.polygons.iter().all(|poly| poly.segment_distance(a, b) >= self.footprint)
    }

    /// The positions of the knots `0..=N` this cycle's half-planes are linearised around: the
    /// solution in force shifted by the cycles since it was solved (held at its end), or the
    /// route ahead of the progress before the first solution.
    fn guess(&self) -> Vec<Point> {
        (0..=self.segments)
            .map(|k| match &self.in_force {
                Some((sol, age)) => {
                    let z = &sol.knots[(k + age + 1).min(self.segments)];
                    std::array::from_fn(|a| self.position(a, &z[a]))
                }
                None => self.route.at(self.progress_s + k as f64 * self.step_s),
            })
            .collect()
    }

    /// Column of variable `j` (`0..4` knot state, `4` snap) of segment or knot `k`, axis `a`.
    fn col(&self, a: usize, k: usize, j: usize) -> usize {
        let per_axis = KNOT * (self.segments + 1) + self.segments;
        if j < KNOT {
            a * per_axis + KNOT * k + j
        } else {
            a * per_axis + KNOT * (self.segments + 1) + k
        }
    }

    /// The half-planes `normal . pos >= offset` of segment `k` of the program at time `t`.
    fn halfplanes(&self, t: f64, k: usize, guess: &[Point]) -> Vec<Row> {
        let h = self.step_s;
        let (a, b) = (guess[k], guess[k + 1]);
        let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let reach = self.v_max * std::f64::consts::SQRT_2 * h + 0.5;
        let mut out = Vec::new();
        for poly in &self.polygons {
            if poly.segment_distance(a, b) > self.clearance + reach {
                continue;
            }
            if let Some((normal, support)) = separating_halfplane(&[a, b], poly) {
                out.push(Row { normal, offset: support + self.clearance, mover: None });
            }
        }
        let tau_mid = (k as f64 + 0.5) * h;
        for (i, m) in self.movers.iter().enumerate() {
            let now = m.predicted(&m.at(t, &self.map), tau_mid, &self.map);
            let speed = now.velocity[0].hypot(now.velocity[1]);
            let centre = now.centre;
            let base = m.radius + self.mover_clearance + speed * h / 2.0;
            let away = [mid[0] - centre[0], mid[1] - centre[1]];
            let horizon = self.segments as f64 * h;
            let (normal, ahead) = separating_normal(away, now.velocity, base + speed * horizon);
            // The disc grows with the prediction time of the segment, or, for a row across the
            // mover's path, with the time at which the mover comes level with the robot.
            let predicted = match ahead {
                Some(along) => (tau_mid + along / speed).min(horizon),
                None => (k + 1) as f64 * h,
            };
            let radius = base + MOVER_GROWTH_M_PER_S * predicted;
            let offset = normal[0] * centre[0] + normal[1] * centre[1] + radius;
            // A row the guess keeps by more than a cycle's reach cannot bind.
            if normal[0] * mid[0] + normal[1] * mid[1] - offset <= reach {
                out.push(Row { normal, offset, mover: Some(i) });
            }
        }
        out
    }

    /// Solves the cycle's program at time `t`; `None` if it is infeasible or fails.
    fn solve(&mut self, t: f64, guess: &[Point]) -> Option<Solution> {
        let (n, h) = (self.segments, self.step_s);
        let slack = 2 * (KNOT * (n + 1) + n);
        // One slack per mover and segment, so that relaxing a far segment relaxes no other.
        let n_var = self.variables();
        let (mut eq, mut ineq) = (Rows::default(), Rows::default());
        for a in 0..2 {
            // Start at the reference's state, end at rest.
            for j in 0..KNOT {
                eq.push([(self.col(a, 0, j), 1.0)], self.state[a][j]);
            }
            for j in 1..KNOT {
                eq.push([(self.col(a, n, j), 1.0)], 0.0);
            }
            // The chain of integrators (Eq. 93): z_{k+1} = exp(A h) z_k + B(h) snap_k.
            for k in 0..n {
                for j in 0..KNOT {
                    let chain = (j..LOCAL).map(|i| {
                        let w = h.powi((i - j) as i32) / factorial(i - j);
                        (self.col(a, k, i), -w)
                    });
                    eq.push(std::iter::once((self.col(a, k + 1, j), 1.0)).chain(chain), 0.0);
                }
            }
            let k_a = &self.planes[a];
            let [lo, hi] = self.bounds[a];
            let limits = [
                (Quantity::Tilt, -self.phi_max, self.phi_max),
                (Quantity::Velocity, -self.v_max, self.v_max),
                (Quantity::Position, lo, hi),
            ];
            for (quantity, lo, hi) in limits {
                let bern = quantity.bernstein(k_a, h);
                for k in 0..n {
                    for row in bern.iter().skip(usize::from(k == 0)) {
                        let coeffs = (0..LOCAL).map(|j| (self.col(a, k, j), row[j]));
                        ineq.push(coeffs.clone(), hi);
                        ineq.push(coeffs.map(|(c, v)| (c, -v)), -lo);
                    }
                }
            }
        }
        let bern: [Vec<[f64; LOCAL]>; 2] =
            std::array::from_fn(|a| Quantity::Position.bernstein(&self.planes[a], h));
        for k in 0..n {
            for Row { normal, offset, mover } in self.halfplanes(t, k, guess) {
                // The start knot is fixed: its row could only make the program infeasible.
                let skip = usize::from(k == 0);
                for (x, y) in bern[0].iter().zip(&bern[1]).skip(skip) {
                    let coeffs = [x, y]
                        .into_iter()
                        .enumerate()
                        .flat_map(|(a, row)| (0..LOCAL).map(move |j| (a, j, row[j])));
                    let coeffs = coeffs.map(|(a, j, v)| (self.col(a, k, j), -normal[a] * v));
                    let relaxed = mover.map(|i| (slack + i * n + k, -1.0));
                    ineq.push(coeffs.chain(relaxed).collect::<Vec<_>>(), -offset);
                }
            }
        }
        for c in slack..n_var {
            ineq.push([(c, -1.0)], 0.0);
        }
        let mut q = std::mem::take(&mut self.q);
        self.slope(&mut q);
        let (a_mat, rhs, m_eq) = stack(eq, ineq, n_var);
        let m = rhs.len();
        let cones = [ZeroConeT(m_eq), NonnegativeConeT(m - m_eq)];
        // Without iterative refinement of the KKT solves, like the static plan's programs
        // (`crate::lp`): it costs much of each solve and changes no status here.
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(MAX_ITERATIONS)
            .iterative_refinement_enable(false)
            .build()
            .expect("clarabel's settings are valid");
        let solver = DefaultSolver::new(&self.hessian, &q, &a_mat, &rhs, &cones, settings);
        self.q = q;
        let mut solver = solver.ok()?;
        solver.solve();
        if solver.solution.status != SolverStatus::Solved {
            return None;
        }
        let x = &solver.solution.x;
        Some(Solution {
            knots: (0..=n)
                .map(|k| std::array::from_fn(|a| std::array::from_fn(|j| x[self.col(a, k, j)])))
                .collect(),
            snaps: (0..n).map(|k| std::array::from_fn(|a| x[self.col(a, k, KNOT)])).collect(),
            relaxed_m: x[slack..].iter().fold(0.0, |m: f64, v| m.max(*v)),
        })
    }

    /// The number of variables of a cycle's program: both axes' knots and snaps, then one
    /// slack per mover and segment.
    fn variables(&self) -> usize {
        2 * (KNOT * (self.segments + 1) + self.segments) + self.movers.len() * self.segments
    }

    /// `P` (upper triangle) of `sum_k |pos_k - g_k|^2 + w h sum snap^2` (clarabel minimises
    /// `x' P x / 2 + q' x`): the same every cycle, so built once, in [`Self::new`].
    fn hessian(&self) -> CscMatrix<f64> {
        let (n, h) = (self.segments, self.step_s);
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut entry = |i: usize, j: usize, v: f64| {
            rows.push(i.min(j));
            cols.push(i.max(j));
            vals.push(v);
        };
        for k in 1..=n {
            for a in 0..2 {
                let c = self.planes[a].c;
                let (p, pdd) = (self.col(a, k, 0), self.col(a, k, 2));
                // (p - c p'' - g)^2, doubled for the 1/2 of the objective.
                entry(p, p, 2.0);
                entry(pdd, pdd, 2.0 * c * c);
                entry(p, pdd, -2.0 * c);
            }
        }
        for k in 0..n {
            for a in 0..2 {
                let u = self.col(a, k, KNOT);
                entry(u, u, 2.0 * SNAP_WEIGHT * h);
            }
        }
        let n_var = self.variables();
        CscMatrix::new_from_triplets(n_var, n_var, rows, cols, vals)
    }

    /// `q` of the objective of [`Self::hessian`] for this cycle's targets `g_k`, the route at
    /// the progress plus `k h`, and of the movers' slacks ([`SLACK_WEIGHT`]), written over
    /// `q` in place.
    fn slope(&self, q: &mut [f64]) {
        let (n, h) = (self.segments, self.step_s);
        let slack = 2 * (KNOT * (n + 1) + n);
        q[..slack].fill(0.0);
        q[slack..].fill(SLACK_WEIGHT);
        for k in 1..=n {
            let target = self.route.at(self.progress_s + k as f64 * h);
            for (a, g) in target.into_iter().enumerate() {
                let (p, pdd) = (self.col(a, k, 0), self.col(a, k, 2));
                q[p] = -2.0 * g;
                q[pdd] = 2.0 * self.planes[a].c * g;
            }
        }
    }
}
