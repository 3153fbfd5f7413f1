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
//! `R` is 1 for the paper's cone and `K` for the polygon ([`crate::ecbf`]). If the nominal
//! `tau_n` satisfies every row it is the QP's answer and is returned as it is, without a solve.
//! Otherwise Clarabel solves it; Clarabel's form is `A x + s = b`, `s >= 0`, so the rows above
//! are stored as `A = [-a (-1); Omega (0); -Omega (0)]`, `b = [-c; tau_max; tau_max]`, and its
//! multipliers `z >= 0` satisfy `tau_v - tau_n + A_tau^T z = 0` (and `rho d = sum z_k` over the
//! barrier rows when relaxed).
//!
//! The solver is set up once per filter, with every entry of `A` stored (zeros included), and
//! each solve overwrites its data in place (`q`, the barrier rows of `A`, `b`): no allocation
//! per step. Clarabel starts every solve from its default point and equilibration is off, so an
//! answer depends on that step's data alone, not on the solves before it (test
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
        /// The barrier rows whose multiplier is positive at the answer (bit `k` for row `k`).
        active_rows: u64,
        /// The relaxed QP's violation `d >= 0` of the barrier rows (0 for the hard QP).
        violation: f64,
        /// What the nominal command lacked of the barrier rows, `max_k c_k - a_k . tau_n`
        /// (<= 0 when only a torque limit was violated).
        deficit: f64,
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
}

/// The rows of the torque limit after the barrier's.
const LIMIT_ROWS: usize = 6;

/// The ECBF-QP safety filter, its solver set up once.
pub struct SafetyFilter {
    torque: TorqueMap,
    relaxation: Option<f64>,
    barriers: usize,
    settings: DefaultSettings<f64>,
    /// `None` only if a clone could not set its solver up again (then every solve falls back).
    solver: Option<DefaultSolver<f64>>,
    /// `A`'s entries, column-major over every row (zeros stored), updated in place.
    a: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    /// The multipliers `z` of the last solve, in row order.
    multipliers: Vec<f64>,
}

impl SafetyFilter {
    /// A filter for the torque map (and its limit) `torque` with `barriers` barrier rows;
    /// `relaxation` is the weight `rho` of the rows' violation (`None`: the hard QP). Validated
    /// by the caller.
    pub fn new(
        torque: TorqueMap,
        relaxation: Option<f64>,
        barriers: usize,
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
        let rows = barriers + LIMIT_ROWS;
        let n = if relaxation.is_some() { 4 } else { 3 };
        let mut filter = Self {
            torque,
            relaxation,
            barriers,
            settings,
            solver: None,
            a: vec![0.0; rows * n],
            b: vec![0.0; rows],
            q: vec![0.0; n],
            multipliers: vec![0.0; rows],
        };
        filter.write_limits();
        filter.solver = filter.set_up();
        if filter.solver.is_none() {
            return Err(ControlError::InvalidConfig {
                field: "tau_max",
                value: torque.tau_max(),
                rule: "the safety filter's QP could not be set up",
            });
        }
        Ok(filter)
    }

    fn rows(&self) -> usize {
        self.barriers + LIMIT_ROWS
    }

    /// The torque limit's rows and, when relaxed, the violation's column: the data that never
    /// changes.
    fn write_limits(&mut self) {
        let (m, r) = (self.rows(), self.barriers);
        let omega = *self.torque.omega();
        for j in 0..3 {
            for i in 0..3 {
                self.a[j * m + r + i] = omega[(i, j)];
                self.a[j * m + r + 3 + i] = -omega[(i, j)];
            }
        }
        if self.relaxation.is_some() {
            for k in 0..r {
                self.a[3 * m + k] = -1.0;
            }
        }
        for bound in &mut self.b[r..] {
            *bound = self.torque.tau_max();
        }
    }

    /// A solver on the current data, `A` with every entry stored.
    fn set_up(&self) -> Option<DefaultSolver<f64>> {
        let (m, n) = (self.rows(), self.q.len());
        let colptr = (0..=n).map(|j| j * m).collect();
        let rowval = (0..n).flat_map(|_| 0..m).collect();
        let a = CscMatrix::new(m, n, colptr, rowval, self.a.clone());
        let mut p = CscMatrix::identity(n);
        if let Some(rho) = self.relaxation {
            p.nzval[3] = rho;
        }
        let cones = [NonnegativeConeT(m)];
        DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, self.settings.clone()).ok()
    }

    /// The constraint rows over `tau_v` as `rows[i] . tau_v <= bounds[i]` for the barrier rows
    /// `barrier` (row order of the module doc; the relaxed QP adds `-d` to the barrier rows).
    pub fn constraints(&self, barrier: &[BarrierRow]) -> (Vec<[f64; 3]>, Vec<f64>) {
        let omega = self.torque.omega();
        let t = self.torque.tau_max();
        let mut rows: Vec<[f64; 3]> = barrier.iter().map(|b| b.a.map(|v| -v)).collect();
        let mut bounds: Vec<f64> = barrier.iter().map(|b| -b.c).collect();
        for sign in [1.0, -1.0] {
            for i in 0..3 {
                rows.push([0, 1, 2].map(|j| sign * omega[(i, j)]));
                bounds.push(t);
            }
        }
        (rows, bounds)
    }

    /// The torque map (and its limit) of the filter.
    pub fn torque(&self) -> &TorqueMap {
        &self.torque
    }

    /// The multipliers `z` of the last solve, in row order (barrier rows, then the limit's).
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
        let fallback =
            |status| Filtered { tau_v: *nominal, outcome: FilterOutcome::Fallback { status } };
        let m = self.rows();
        for (k, row) in barrier.iter().enumerate() {
            for j in 0..3 {
                self.a[j * m + k] = -row.a[j];
            }
            self.b[k] = -row.c;
        }
        for (qi, t) in self.q.iter_mut().zip(nominal) {
            *qi = -t;
        }
        if self.solver.is_none() {
            self.solver = self.set_up();
        }
        let Some(solver) = self.solver.as_mut() else {
            return fallback(SolverStatus::NumericalError);
        };
        if solver
            .update_A(&self.a)
            .and(solver.update_b(&self.b))
            .and(solver.update_q(&self.q))
            .is_err()
        {
            return fallback(SolverStatus::NumericalError);
        }
        solver.solve();
        let solution = &solver.solution;
        let x = [solution.x[0], solution.x[1], solution.x[2]];
        let violation = if self.q.len() == 4 { solution.x[3].max(0.0) } else { 0.0 };
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if x.iter().all(|v| v.is_finite()) && violation.is_finite() =>
            {
                self.multipliers.copy_from_slice(&solution.z);
                let active_rows = (0..self.barriers)
                    .filter(|&k| self.multipliers[k] > 1e-9)
                    .fold(0u64, |bits, k| bits | 1 << k);
                let deficit = barrier
                    .iter()
                    .map(|b| b.c - b.a.iter().zip(nominal).map(|(a, t)| a * t).sum::<f64>())
                    .fold(f64::NEG_INFINITY, f64::max);
                let outcome = FilterOutcome::Solved { active_rows, violation, deficit };
                Filtered { tau_v: x, outcome }
            }
            status => fallback(status),
        }
    }
}

impl Clone for SafetyFilter {
    /// A filter with the same data and a solver of its own (a Clarabel solver is not `Clone`).
    fn clone(&self) -> Self {
        let mut copy = Self {
            torque: self.torque,
            relaxation: self.relaxation,
            barriers: self.barriers,
            settings: self.settings.clone(),
            solver: None,
            a: self.a.clone(),
            b: self.b.clone(),
            q: self.q.clone(),
            multipliers: self.multipliers.clone(),
        };
        copy.solver = copy.set_up();
        copy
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

    #[test]
    fn an_answer_does_not_depend_on_the_solves_before_it() {
        let torque = TorqueMap::new(&Params::default(), 10.0);
        for relaxation in [None, Some(100.0)] {
            let fresh = |nominal: [f64; 3], c| {
                SafetyFilter::new(torque, relaxation, 2).unwrap().filter(&nominal, &rows(c))
            };
            let mut reused = SafetyFilter::new(torque, relaxation, 2).unwrap();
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
