//! The safety filter: one QP over the three virtual torques (paper Section 3.3, Eq. 59-60),
//! solved with Clarabel.
//!
//! ```text
//! minimise   1/2 |tau_v - tau_n|^2 (+ 1/2 rho d^2)
//! subject to a . tau_v (+ d) >= c           (ECBF condition, row 0)
//!            Omega tau_v <= tau_max         (rows 1-3)
//!           -Omega tau_v <= tau_max         (rows 4-6)
//! ```
//!
//! If the nominal `tau_n` satisfies every row it is the QP's answer and is returned as it is,
//! without a solve. Otherwise Clarabel solves it; Clarabel's form is `A x + s = b`, `s >= 0`,
//! so the rows above are stored as `A = [-a (-1); Omega (0); -Omega (0)]`,
//! `b = [-c; tau_max; tau_max]`, and its multipliers `z >= 0` satisfy
//! `tau_v - tau_n + A_tau^T z = 0` (and `rho d = z_0` when relaxed).
//!
//! Hard (the paper's QP, the default) or relaxed. The barrier's input gain `a = -2 phi g`
//! vanishes at upright, where `h'' = -2 |phi'|^2` whatever the torque: crossing upright faster
//! than `theta_max sqrt(l1 / 2)` (0.22 rad/s for the paper's numbers) violates the condition
//! with almost no authority to restore it, so the hard QP demands a torque of order
//! `deficit / |a|` for a step or two (up to the torque limit) or is infeasible. With a finite
//! `rho` the condition's violation `d` is penalised instead; where the condition has authority
//! (`rho |a|^2 >> 1`, i.e. away from upright) it is still met to within `1 / (1 + rho |a|^2)`
//! of its deficit. Measured with HSMC-ESO under 0.1 s pushes of 30, 40, 60, 80 N on the body
//! (`tests/safety.rs` setup, `rho = 100`): the same peak tilt as the hard QP (to 1e-4 rad), with
//! peak wheel torques of 0.58, 1.0, 3.2, 9.2 N m instead of 3.3, 10, 10, 10 N m (the limit).
//!
//! Fallback: when the hard QP is infeasible (no admissible torque meets the condition: the
//! state has outrun the torque limit, or it crosses upright too fast, see above), or the solver
//! fails for any reason, the filter returns the nominal command (which itself drives the tilt
//! back) for the torque map to clip to the limit ([`FilterOutcome::Fallback`]). A relaxed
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
        /// Multipliers `z` of rows 0-6 (ECBF, `Omega tau_v <= tau_max`, `-Omega tau_v <=
        /// tau_max`), for checking the optimality conditions.
        multipliers: [f64; 7],
        /// The relaxed QP's violation `d >= 0` of the ECBF condition (0 for the hard QP).
        violation: f64,
        /// What the nominal command lacked of the condition, `c - a . tau_n` (<= 0 when only
        /// a torque limit was violated).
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
    /// Whether the ECBF condition was given up: infeasible, solver failure, or a relaxed answer
    /// that leaves more than 1 % of the nominal's deficit unmet (away from upright the relaxed
    /// QP leaves ~0.04 %, see the module doc).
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

/// The ECBF-QP safety filter.
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    torque: TorqueMap,
    relaxation: Option<f64>,
    settings: DefaultSettings<f64>,
}

impl SafetyFilter {
    /// A filter for the torque map (and its limit) `torque`; `relaxation` is the weight `rho`
    /// of the condition's violation (`None`: the hard QP). Validated by the caller.
    pub fn new(torque: TorqueMap, relaxation: Option<f64>) -> Result<Self, ControlError> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .map_err(|_| ControlError::InvalidConfig {
                field: "tau_max",
                value: torque.tau_max(),
                rule: "QP solver settings rejected",
            })?;
        Ok(Self { torque, relaxation, settings })
    }

    /// The seven constraint rows over `tau_v` as `rows[i] . tau_v <= bounds[i]` (row order of
    /// the module doc; the relaxed QP adds `-d` to row 0).
    pub fn constraints(&self, barrier: &BarrierRow) -> ([[f64; 3]; 7], [f64; 7]) {
        let omega = self.torque.omega();
        let t = self.torque.tau_max();
        let mut rows = [[0.0; 3]; 7];
        rows[0] = barrier.a.map(|v| -v);
        for i in 0..3 {
            for j in 0..3 {
                rows[1 + i][j] = omega[(i, j)];
                rows[4 + i][j] = -omega[(i, j)];
            }
        }
        (rows, [-barrier.c, t, t, t, t, t, t])
    }

    /// The safe command closest to `nominal`.
    pub fn filter(&self, nominal: &[f64; 3], barrier: &BarrierRow) -> Filtered {
        if barrier.holds(nominal) && self.torque.within_limits(nominal) {
            return Filtered { tau_v: *nominal, outcome: FilterOutcome::Nominal };
        }
        let (rows, bounds) = self.constraints(barrier);
        let n = if self.relaxation.is_some() { 4 } else { 3 };
        let mut p_rows = vec![vec![0.0; n]; n];
        let mut a_rows = vec![vec![0.0; n]; 7];
        for (i, row) in p_rows.iter_mut().enumerate().take(3) {
            row[i] = 1.0;
        }
        for (dst, src) in a_rows.iter_mut().zip(&rows) {
            dst[..3].copy_from_slice(src);
        }
        if let Some(rho) = self.relaxation {
            p_rows[3][3] = rho;
            a_rows[0][3] = -1.0;
        }
        let mut q = vec![0.0; n];
        for (qi, t) in q.iter_mut().zip(nominal) {
            *qi = -t;
        }
        let p = CscMatrix::from(p_rows.iter().map(|r| r.iter()));
        let a = CscMatrix::from(a_rows.iter().map(|r| r.iter()));
        let cones = [NonnegativeConeT(7)];
        let fallback =
            |status| Filtered { tau_v: *nominal, outcome: FilterOutcome::Fallback { status } };
        let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &bounds, &cones, self.settings.clone())
        else {
            return fallback(SolverStatus::NumericalError);
        };
        solver.solve();
        let solution = &solver.solution;
        let x = [solution.x[0], solution.x[1], solution.x[2]];
        let violation = if n == 4 { solution.x[3].max(0.0) } else { 0.0 };
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if x.iter().all(|v| v.is_finite()) && violation.is_finite() =>
            {
                let mut multipliers = [0.0; 7];
                multipliers.copy_from_slice(&solution.z);
                let deficit =
                    barrier.c - barrier.a.iter().zip(nominal).map(|(a, t)| a * t).sum::<f64>();
                let outcome = FilterOutcome::Solved { multipliers, violation, deficit };
                Filtered { tau_v: x, outcome }
            }
            status => fallback(status),
        }
    }
}
