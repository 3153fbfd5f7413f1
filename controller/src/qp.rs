//! The safety filter: one QP over the three virtual torques (paper Section 3.3, Eq. 59-60),
//! solved with Clarabel.
//!
//! ```text
//! minimise   1/2 |tau_v - tau_n|^2 (+ 1/2 rho d^2)
//! subject to a_k . tau_v (+ d) >= c_k      (the barrier's rows k = 0..R, crate::ecbf)
//!            Omega tau_v <= tau_max        (rows R..R+3)
//!           -Omega tau_v <= tau_max        (rows R+3..R+6)
//! ```
//!
//! `R` is 1 for the paper's cone and `K` for the polygon ([`crate::ecbf`]), plus, with
//! `[safety] filter = "tilt+obstacles"`, the obstacle rows ([`crate::ecbf::obstacle`]) last.
//! Those are soft: they share one slack `e >= 0` with the exact (L1) penalty `w e`,
//!
//! ```text
//! a_k . tau_v + e >= c_k   (obstacle rows),   e >= 0,   cost + OBSTACLE_PENALTY e
//! ```
//!
//! so that `e = 0` (the rows hold exactly) whenever a torque within the limit meets them with
//! the tilt rows (the penalty exceeds every multiplier such a solution has), and otherwise the
//! tilt rows and the limit stay hard while the obstacle rows give
//! ([`Filtered::relaxed_obstacles`]). If the nominal
//! `tau_n` satisfies every row it is the QP's answer and is returned as it is, without a solve.
//! Otherwise the exact dual active-set solver (`crate::active_set`, Goldfarb-Idnani with the
//! KKT conditions checked on its answer) solves it in fixed-size arrays, 0.5 to 2 us; only when
//! it finds no answer (the QP is infeasible) does Clarabel solve it and decide. Clarabel's form
//! is `A x + s = b`, `s >= 0`, so the rows above are stored as
//! `A = [-a (-1); Omega (0); -Omega (0)]`, `b = [-c; tau_max; tau_max]`, and the multipliers
//! `z >= 0` of both solvers satisfy `tau_v - tau_n + A_tau^T z = 0` (and `rho d = sum z_k`
//! over the barrier rows when relaxed).
//!
//! Both are set up once per filter (Clarabel with every entry of `A` stored, zeros included),
//! and each solve overwrites their data in place: the step allocates nothing
//! (`tests/allocations.rs`) except when Clarabel is asked, whose solve allocates once (its
//! timers' map). Clarabel starts every solve from its default point and equilibration is off,
//! and the exact solver starts from the unconstrained minimum, so an answer depends on that
//! step's data alone, not on the solves before it (test
//! `an_answer_does_not_depend_on_the_solves_before_it`).
//!
//! Hard (the default) or relaxed. With the paper's cone the barrier's input gain `a = -2 phi g`
//! vanishes at upright, where `h'' = -2 |phi'|^2` whatever the torque: crossing upright faster
//! than `theta_max sqrt(l1 / 2)` (0.22 rad/s for the paper's numbers) violates the condition
//! with almost no authority to restore it, so the hard QP demands a torque of order
//! `deficit / |a|` for a step or two (up to the torque limit) or is infeasible; the polygon's
//! rows never lose their authority and its hard QP is feasible wherever
//! [`crate::ecbf::polygon`] proves it. With a finite `rho` the rows' common violation `d` is
//! penalised instead; where the condition has authority (`rho |a|^2 >> 1`) it is still met to
//! within `1 / (1 + rho |a|^2)` of its deficit.
//!
//! Fallback: when the hard QP is infeasible (no admissible torque meets the condition: the
//! state has outrun the torque limit, or it crosses upright too fast under the cone), or the
//! solver fails for any reason, the filter returns the nominal command (which itself drives the
//! tilt back) for the torque map to clip to the limit ([`FilterOutcome::Fallback`]). A relaxed
//! answer that does not meet the condition is this QP's fallback by design and is reported as
//! such too ([`Filtered::gave_up`]); the controller flags both `QP_FALLBACK`.

use crate::ControlError;
use crate::active_set::{ActiveSet, MAX_DIM, Row};
use crate::ecbf::BarrierRow;
use crate::torque::TorqueMap;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};

/// What the filter did with a nominal command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterOutcome {
    /// The nominal command satisfied every constraint; no solve.
    Nominal,
    /// The QP was solved.
    Solved {
        /// The relaxed QP's violation `d >= 0` of the barrier rows (0 for the hard QP).
        violation: f64,
        /// What the nominal command lacked of the barrier rows, `max_k c_k - a_k . tau_n`
        /// (<= 0 when only a torque limit was violated).
        deficit: f64,
        /// The obstacle rows' slack `e >= 0` (0 when they held).
        relaxed: f64,
    },
    /// Infeasible or failed; the nominal command is passed on.
    Fallback {
        /// The solver's status (infeasible, numerical error, ...).
        status: SolverStatus,
    },
}

/// The filter's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered {
    /// The safe virtual torques.
    pub tau_v: [f64; 3],
    /// How they were obtained.
    pub outcome: FilterOutcome,
}

impl Filtered {
    /// Whether the barrier was given up: infeasible, solver failure, or a relaxed answer that
    /// leaves more than 1 % of the nominal's deficit unmet (where the rows have authority the
    /// relaxed QP leaves ~0.04 %, see the module doc).
    pub fn gave_up(&self) -> bool {
        match self.outcome {
            FilterOutcome::Nominal => false,
            FilterOutcome::Solved { violation, deficit, .. } => {
                violation > 0.01 * deficit.max(0.0) + 1e-8
            }
            FilterOutcome::Fallback { .. } => true,
        }
    }

    /// Whether the obstacle rows were relaxed (their slack beyond the solver's accuracy).
    pub fn relaxed_obstacles(&self) -> bool {
        matches!(self.outcome, FilterOutcome::Solved { relaxed, .. } if relaxed > RELAXED_BEYOND)
    }
}

/// The exact penalty `w` of the obstacle rows' slack: above every multiplier of a solution
/// that meets them (a multiplier `z` moves the torque by `|a| z`, `|a|` of order 100 for the
/// paper's robot, so `z <= 1` covers a change far beyond the torque limit).
const OBSTACLE_PENALTY: f64 = 100.0;

/// A slack of the obstacle rows above this counts as relaxed (the solver's tolerances are
/// 1e-10).
const RELAXED_BEYOND: f64 = 1e-6;

/// The rows of the torque limit after the barrier's.
const LIMIT_ROWS: usize = 6;

/// One Clarabel solver set up once for a number of barrier rows (the last `soft` of them
/// sharing the penalised slack) and the torque limit, its data overwritten in place at every
/// solve.
struct Qp {
    solver: Option<DefaultSolver<f64>>,
    /// How many of the barrier rows (the last) are soft.
    soft: usize,
    /// `A`'s entries, column-major over every row (zeros stored).
    a: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
}

/// A solved QP: the torques, the barrier rows' violation, the soft rows' slack and the
/// multipliers in row order.
struct Solution<'s> {
    x: [f64; 3],
    violation: f64,
    relaxed: f64,
    z: &'s [f64],
}

impl Qp {
    fn new(
        torque: &TorqueMap,
        relaxation: Option<f64>,
        (barriers, soft): (usize, usize),
        settings: &DefaultSettings<f64>,
    ) -> Self {
        let slack_row = usize::from(soft > 0);
        let rows = barriers + LIMIT_ROWS + slack_row;
        let n = 3 + usize::from(relaxation.is_some()) + slack_row;
        let mut qp = Self {
            solver: None,
            soft,
            a: vec![0.0; rows * n],
            b: vec![0.0; rows],
            q: vec![0.0; n],
        };
        let omega = torque.omega();
        for j in 0..3 {
            for i in 0..3 {
                qp.a[j * rows + barriers + i] = omega[(i, j)];
                qp.a[j * rows + barriers + 3 + i] = -omega[(i, j)];
            }
        }
        if relaxation.is_some() {
            for k in 0..barriers - soft {
                qp.a[3 * rows + k] = -1.0;
            }
        }
        if soft > 0 {
            // The soft rows' slack, its column last: a_k . tau + e >= c_k and -e <= 0.
            let column = (n - 1) * rows;
            for k in barriers - soft..barriers {
                qp.a[column + k] = -1.0;
            }
            qp.a[column + rows - 1] = -1.0;
            qp.q[n - 1] = OBSTACLE_PENALTY;
        }
        for bound in &mut qp.b[barriers..barriers + LIMIT_ROWS] {
            *bound = torque.tau_max();
        }
        qp.solver = qp.set_up(relaxation, settings);
        qp
    }

    /// A solver on the current data, `A` with every entry stored.
    fn set_up(
        &self,
        relaxation: Option<f64>,
        settings: &DefaultSettings<f64>,
    ) -> Option<DefaultSolver<f64>> {
        let (m, n) = (self.b.len(), self.q.len());
        let colptr = (0..=n).map(|j| j * m).collect();
        let rowval = (0..n).flat_map(|_| 0..m).collect();
        let a = CscMatrix::new(m, n, colptr, rowval, self.a.clone());
        let mut p = CscMatrix::identity(n);
        if let Some(rho) = relaxation {
            p.nzval[3] = rho;
        }
        if self.soft > 0 {
            p.nzval[n - 1] = 0.0; // the soft rows' slack costs linearly
        }
        let cones = [NonnegativeConeT(m)];
        DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, settings.clone()).ok()
    }

    /// Solves for `nominal` under the barrier rows `rows` (as many as it was set up for).
    fn solve<'r>(
        &mut self,
        nominal: &[f64; 3],
        rows: impl Iterator<Item = &'r BarrierRow>,
    ) -> Result<Solution<'_>, SolverStatus> {
        let m = self.b.len();
        for (k, row) in rows.enumerate() {
            for j in 0..3 {
                self.a[j * m + k] = -row.a[j];
            }
            self.b[k] = -row.c;
        }
        for (qi, t) in self.q.iter_mut().zip(nominal) {
            *qi = -t;
        }
        let solver = self.solver.as_mut().ok_or(SolverStatus::NumericalError)?;
        solver
            .update_A(&self.a)
            .and(solver.update_b(&self.b))
            .and(solver.update_q(&self.q))
            .map_err(|_| SolverStatus::NumericalError)?;
        solver.solve();
        let solution = &solver.solution;
        let x = [solution.x[0], solution.x[1], solution.x[2]];
        let tilt_slacks = self.q.len() - 3 - usize::from(self.soft > 0);
        let violation = if tilt_slacks == 1 { solution.x[3].max(0.0) } else { 0.0 };
        let relaxed = if self.soft > 0 { solution.x[self.q.len() - 1].max(0.0) } else { 0.0 };
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if x.iter().all(|v| v.is_finite()) && (violation + relaxed).is_finite() =>
            {
                Ok(Solution { x, violation, relaxed, z: &solution.z })
            }
            status => Err(status),
        }
    }
}

/// The ECBF-QP safety filter, its solvers set up once.
pub struct SafetyFilter {
    torque: TorqueMap,
    relaxation: Option<f64>,
    barriers: usize,
    /// How many of the barrier rows (the last) are the soft obstacle rows.
    soft: usize,
    settings: DefaultSettings<f64>,
    /// The exact dual active-set solver, asked first.
    exact: ActiveSet,
    /// Clarabel on every row, asked when the exact solver finds no answer.
    full: Qp,
    /// The multipliers `z` of the last solve, in the full QP's row order.
    multipliers: Vec<f64>,
}

impl SafetyFilter {
    /// A filter for the torque map (and its limit) `torque` with `barriers` barrier rows, the
    /// last `soft` of them the soft obstacle rows; `relaxation` is the weight `rho` of the tilt
    /// rows' violation (`None`: the hard QP). Validated by the caller.
    pub fn new(
        torque: TorqueMap,
        relaxation: Option<f64>,
        barriers: usize,
        soft: usize,
    ) -> Result<Self, ControlError> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .equilibrate_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .map_err(|_| ControlError::InvalidConfig {
                field: "tau_max",
                value: torque.tau_max(),
                rule: "QP solver settings rejected",
            })?;
        let filter = Self::with_settings(torque, relaxation, (barriers, soft), settings);
        if filter.full.solver.is_none() {
            return Err(ControlError::InvalidConfig {
                field: "tau_max",
                value: torque.tau_max(),
                rule: "the safety filter's QP could not be set up",
            });
        }
        Ok(filter)
    }

    fn with_settings(
        torque: TorqueMap,
        relaxation: Option<f64>,
        (barriers, soft): (usize, usize),
        settings: DefaultSettings<f64>,
    ) -> Self {
        let full = Qp::new(&torque, relaxation, (barriers, soft), &settings);
        let exact = exact_solver(&torque, relaxation, (barriers, soft));
        Self {
            torque,
            relaxation,
            barriers,
            soft,
            settings,
            exact,
            full,
            multipliers: vec![0.0; barriers + LIMIT_ROWS + usize::from(soft > 0)],
        }
    }

    /// The torque map (and its limit) of the filter.
    pub fn torque(&self) -> &TorqueMap {
        &self.torque
    }

    /// The multipliers `z` of the last solve, in row order (barrier rows, then the limit's,
    /// then the soft rows' slack's when there are soft rows).
    pub fn multipliers(&self) -> &[f64] {
        &self.multipliers
    }

    /// The safe command closest to `nominal` under the barrier rows `barrier` (as many as the
    /// filter was made for).
    pub fn filter(&mut self, nominal: &[f64; 3], barrier: &[BarrierRow]) -> Filtered {
        debug_assert_eq!(barrier.len(), self.barriers);
        if barrier.iter().all(|b| b.holds(nominal)) && self.torque.within_limits(nominal) {
            return Filtered { tau_v: *nominal, outcome: FilterOutcome::Nominal };
        }
        let lack = |b: &BarrierRow| b.c - b.a.iter().zip(nominal).map(|(a, t)| a * t).sum::<f64>();
        let deficit = barrier.iter().map(lack).fold(f64::NEG_INFINITY, f64::max);
        let answer = match self.solve_exact(nominal, barrier) {
            Some(answer) => Ok(answer),
            None => self.solve_clarabel(nominal, barrier),
        };
        match answer {
            Ok((x, violation, relaxed)) => {
                let outcome = FilterOutcome::Solved { violation, deficit, relaxed };
                Filtered { tau_v: x, outcome }
            }
            Err(status) => {
                Filtered { tau_v: *nominal, outcome: FilterOutcome::Fallback { status } }
            }
        }
    }

    /// The QP solved by the exact dual active-set method ([`crate::active_set`]), if it finds
    /// the answer.
    fn solve_exact(
        &mut self,
        nominal: &[f64; 3],
        barrier: &[BarrierRow],
    ) -> Option<([f64; 3], f64, f64)> {
        for (row, b) in self.exact.rows.iter_mut().zip(barrier) {
            row.n[..3].copy_from_slice(&b.a);
            row.b = b.c;
        }
        for (c, t) in self.exact.c.iter_mut().zip(nominal) {
            *c = -t;
        }
        let x = self.exact.solve()?;
        let violation = if self.relaxation.is_some() { x[3].max(0.0) } else { 0.0 };
        let relaxed =
            if self.soft > 0 { x[3 + usize::from(self.relaxation.is_some())] } else { 0.0 };
        let tau = [x[0], x[1], x[2]];
        if !(tau.iter().all(|v| v.is_finite()) && (violation + relaxed).is_finite()) {
            return None;
        }
        self.multipliers.copy_from_slice(&self.exact.z);
        Some((tau, violation, relaxed.max(0.0)))
    }

    /// The QP solved by Clarabel, which also tells an infeasible one.
    fn solve_clarabel(
        &mut self,
        nominal: &[f64; 3],
        barrier: &[BarrierRow],
    ) -> Result<([f64; 3], f64, f64), SolverStatus> {
        let s = self.full.solve(nominal, barrier.iter())?;
        self.multipliers.copy_from_slice(s.z);
        Ok((s.x, s.violation, s.relaxed))
    }
}

/// The exact solver of the filter's QP: the torques, then `d` when `relaxation` is given, then
/// the soft rows' slack `e` when there are soft rows; the barrier rows (their torque
/// coefficients written at each solve), the torque limit's rows and `e >= 0`, in Clarabel's
/// row order.
fn exact_solver(
    torque: &TorqueMap,
    relaxation: Option<f64>,
    (barriers, soft): (usize, usize),
) -> ActiveSet {
    let mut g = vec![1.0; 3];
    g.extend(relaxation);
    let slack = (soft > 0).then_some(g.len());
    if slack.is_some() {
        g.push(0.0); // the slack costs linearly
    }
    let mut exact = ActiveSet::new(&g, barriers + LIMIT_ROWS + usize::from(soft > 0));
    for (k, row) in exact.rows[..barriers].iter_mut().enumerate() {
        match slack {
            Some(e) if k >= barriers - soft => row.n[e] = 1.0,
            _ if relaxation.is_some() => row.n[3] = 1.0,
            _ => {}
        }
    }
    let omega = torque.omega();
    for i in 0..3 {
        let mut n = [0.0; MAX_DIM];
        for (j, nj) in n.iter_mut().enumerate().take(3) {
            *nj = omega[(i, j)];
        }
        let b = -torque.tau_max();
        exact.rows[barriers + i] = Row { n: n.map(|v| -v), b };
        exact.rows[barriers + 3 + i] = Row { n, b };
    }
    if let Some(e) = slack {
        exact.rows[barriers + LIMIT_ROWS].n[e] = 1.0;
        exact.c[e] = OBSTACLE_PENALTY;
    }
    exact
}

impl Clone for SafetyFilter {
    /// A filter with the same settings and solvers of its own (a Clarabel solver is not
    /// `Clone`); every answer depends on its step's data alone, so the copy answers alike.
    fn clone(&self) -> Self {
        let rows = (self.barriers, self.soft);
        Self::with_settings(self.torque, self.relaxation, rows, self.settings.clone())
    }
}

impl std::fmt::Debug for SafetyFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SafetyFilter")
            .field("torque", &self.torque)
            .field("relaxation", &self.relaxation)
            .field("barriers", &self.barriers)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Params;

    fn rows(c: f64) -> [BarrierRow; 2] {
        [BarrierRow { a: [-24.0, 3.0, 0.0], c }, BarrierRow { a: [5.0, -24.0, 0.0], c: c / 2.0 }]
    }

    /// With 16 hard rows and 4 soft ones, the answer meets the KKT conditions of the whole QP
    /// with the reported multipliers: stationarity in the torques and in the soft rows' slack,
    /// and every row held (the soft ones with it).
    #[test]
    fn the_answer_with_soft_rows_meets_the_whole_qps_kkt_conditions() {
        let torque = TorqueMap::new(&Params::default(), 10.0);
        let omega = torque.omega();
        let mut filter = SafetyFilter::new(torque, None, 20, 4).unwrap();
        let mut solved = 0;
        for case in 0..40 {
            let angle = case as f64 * 0.7;
            let rows: Vec<BarrierRow> = (0..20)
                .map(|k| {
                    let t = angle + k as f64 * std::f64::consts::TAU / 16.0;
                    let scale = if k < 16 { 24.0 } else { 150.0 };
                    let c =
                        if k < 16 { -1.0 + 0.4 * (case % 5) as f64 } else { 20.0 - case as f64 };
                    BarrierRow { a: [scale * t.cos(), scale * t.sin(), 0.0], c }
                })
                .collect();
            let nominal = [0.1 * angle.sin(), -0.2, 0.05];
            let out = filter.filter(&nominal, &rows);
            let FilterOutcome::Solved { relaxed, .. } = out.outcome else { continue };
            solved += 1;
            let z = filter.multipliers();
            for j in 0..3 {
                let mut g = out.tau_v[j] - nominal[j];
                for (k, row) in rows.iter().enumerate() {
                    g -= z[k] * row.a[j];
                }
                for i in 0..3 {
                    g += (z[20 + i] - z[23 + i]) * omega[(i, j)];
                }
                assert!(g.abs() < 1e-6, "case {case}: stationarity in tau_{j}: {g}");
            }
            let slack = OBSTACLE_PENALTY - z[16..20].iter().sum::<f64>() - z[26];
            assert!(slack.abs() < 1e-6, "case {case}: stationarity in the slack: {slack}");
            for (k, row) in rows.iter().enumerate() {
                let lhs: f64 = row.a.iter().zip(&out.tau_v).map(|(a, t)| a * t).sum();
                let give = if k < 16 { 0.0 } else { relaxed };
                assert!(lhs + give >= row.c - 1e-6, "case {case}: row {k}");
            }
        }
        assert!(solved >= 20, "{solved} of 40 cases solved a QP");
    }

    /// The QP's cost `1/2 |tau - nominal|^2 + w e (+ rho/2 d^2)` of an answer, and its largest
    /// miss of a row.
    fn cost(
        rows: &[BarrierRow],
        nominal: &[f64; 3],
        (tau, violation, relaxed): ([f64; 3], f64, f64),
        relaxation: Option<f64>,
    ) -> (f64, f64) {
        let miss = rows.iter().enumerate().map(|(k, r)| {
            let give = if k >= 16 { relaxed } else { violation };
            r.c - r.a.iter().zip(&tau).map(|(a, t)| a * t).sum::<f64>() - give
        });
        let torque = TorqueMap::new(&Params::default(), 10.0);
        let limit = torque.wheel(&tau).map(|t| t.abs() - torque.tau_max());
        let distance: f64 = tau.iter().zip(nominal).map(|(a, b)| (a - b) * (a - b)).sum();
        let rho = relaxation.unwrap_or(0.0);
        let value = 0.5 * distance + OBSTACLE_PENALTY * relaxed + 0.5 * rho * violation * violation;
        (value, miss.chain(limit.iter().copied()).chain([-relaxed]).fold(0.0, f64::max))
    }

    /// Wherever Clarabel solves the QP the exact solver gives the same answer (to Clarabel's
    /// tolerances: no higher a cost, every row held), and it gives none where Clarabel finds the QP infeasible: a sweep of 16 hard
    /// tilt rows (hard and relaxed) and 4 soft rows that hold, that give against each other,
    /// and that give until the torque limit pins them.
    #[test]
    fn the_exact_answer_is_clarabels_and_found_wherever_the_qp_is_feasible() {
        let torque = TorqueMap::new(&Params::default(), 10.0);
        for relaxation in [None, Some(100.0)] {
            let mut filter = SafetyFilter::new(torque, relaxation, 20, 4).unwrap();
            let (mut feasible, mut infeasible, mut pinned) = (0, 0, 0);
            for case in 0..300 {
                let (beta, angle) = (case as f64 * 0.37, case as f64 * 0.7);
                let amplitude = 0.5 * (case % 5) as f64;
                let wall = [-40.0, 30.0, 400.0, 3000.0][case % 4];
                let rows: Vec<BarrierRow> = (0..20)
                    .map(|k| {
                        if k < 16 {
                            let t = k as f64 * std::f64::consts::TAU / 16.0;
                            // Case 4 of 5: infeasible (every side asks for a push out); 3: so
                            // loose that the torque limit pins the soft rows instead.
                            let c = match case % 5 {
                                4 => 0.5,
                                3 => -1000.0,
                                _ => -1.0 + amplitude * (t - beta).cos(),
                            };
                            BarrierRow { a: [24.0 * t.cos(), 24.0 * t.sin(), 0.0], c }
                        } else {
                            let t = angle + (k - 16) as f64 * std::f64::consts::FRAC_PI_2;
                            let c = match k {
                                16 | 17 => wall / (k - 15) as f64,
                                // Opposite walls that pin each other, or not.
                                18 if (case / 20) % 2 == 0 => -50.0,
                                _ => -5000.0,
                            };
                            BarrierRow { a: [150.0 * t.cos(), 150.0 * t.sin(), 0.0], c }
                        }
                    })
                    .collect();
                let nominal = [0.1 * angle.sin(), -0.2, 0.05 * (case % 3) as f64];
                let clarabel = filter.solve_clarabel(&nominal, &rows);
                let ours = filter.solve_exact(&nominal, &rows);
                let Ok((x, violation, relaxed)) = clarabel else {
                    assert_eq!(ours, None, "case {case}: an answer to an infeasible QP");
                    infeasible += 1;
                    continue;
                };
                let (y, our_violation, our_relaxed) =
                    ours.unwrap_or_else(|| panic!("case {case}: no exact answer, Clarabel {x:?}"));
                // Clarabel's gap is relative to a cost of up to w e ~ 3e5 and it misses rows
                // by up to ~1e-9: compare the costs, ours no more than Clarabel's but for what
                // its misses gain (at most our multipliers times the miss), every row held by
                // ours.
                let (cost, our_cost) = (
                    cost(&rows, &nominal, (x, violation, relaxed), relaxation),
                    cost(&rows, &nominal, (y, our_violation, our_relaxed), relaxation),
                );
                assert!(our_cost.1 <= 1e-9, "case {case}: a row missed by {}", our_cost.1);
                let gain = filter.multipliers().iter().sum::<f64>() * cost.1;
                assert!(our_cost.0 <= cost.0 + gain + 1e-10 * (1.0 + cost.0), "case {case}");
                assert!(torque.within_limits(&y) || !torque.within_limits(&x), "case {case}");
                // The cost is strongly convex in the torques: Clarabel's answer is as far
                // from the minimiser as its excess cost allows (it is off by up to 1e-3 N m
                // where w e dominates the cost).
                let apart: f64 = x.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum();
                let excess = cost.0 + gain - our_cost.0 + 1e-10 * (1.0 + cost.0);
                assert!(apart <= 2.0 * excess, "case {case}: {x:?} against {y:?}");
                feasible += 1;
                pinned += usize::from(!torque.within_limits(&[y[0] * 1.001, y[1] * 1.001, y[2]]));
            }
            assert!(feasible >= 100 && pinned >= 5, "{feasible} feasible, {pinned} at the limit");
            assert!(
                infeasible >= 20 || relaxation.is_some() && infeasible == 0,
                "{infeasible} infeasible"
            );
        }
    }

    #[test]
    fn an_answer_does_not_depend_on_the_solves_before_it() {
        let torque = TorqueMap::new(&Params::default(), 10.0);
        for relaxation in [None, Some(100.0)] {
            let fresh = |nominal: [f64; 3], c| {
                SafetyFilter::new(torque, relaxation, 2, 0).unwrap().filter(&nominal, &rows(c))
            };
            let mut reused = SafetyFilter::new(torque, relaxation, 2, 0).unwrap();
            for (i, &c) in [5.0, 40.0, -3.0, 12.5, 80.0, 5.0].iter().enumerate() {
                let nominal = [0.3 * i as f64, -0.2, 0.1];
                let answer = reused.filter(&nominal, &rows(c));
                assert_eq!(answer, fresh(nominal, c), "solve {i}, relaxation {relaxation:?}");
                assert_eq!(
                    answer,
                    reused.clone().filter(&nominal, &rows(c)),
                    "a clone answers alike"
                );
            }
        }
    }
}
