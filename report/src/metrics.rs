//! The figures of merit of one run, recomputed from its trace: the paper's ISE, ITSE, IAE and
//! ITAE per output (Section 4) with the very accumulator the runners use
//! ([`sim::metrics::MetricsAccumulator`]), plus the tilt bound's record.

use super::trace::RunTrace;
use samples::command_flags;
use serde::{Deserialize, Serialize};
use sim::lockstep::GOAL_TOLERANCE;
use sim::metrics::{Criteria, MetricsAccumulator};
use std::collections::BTreeMap;

/// What the report tables list for one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// ISE, ITSE, IAE, ITAE of truth against reference per output (`x`, `y`, `phi_x`, `phi_y`,
    /// `phi_z`).
    pub metrics: BTreeMap<String, Criteria>,
    /// Largest tilt from vertical `sqrt(phi_x^2 + phi_y^2)` \[rad\].
    pub max_tilt_rad: f64,
    /// The tilt bound `theta_max` of the scenario's controller (Eq. 58) \[rad\].
    pub tilt_bound_rad: f64,
    /// Simulated time spent with the tilt at or inside the bound: the fraction of steps inside
    /// times the run's span \[s\].
    pub time_inside_bound_s: f64,
    /// The same as a fraction of the run's steps.
    pub fraction_inside_bound: f64,
    /// Arrival at the goal (within [`GOAL_TOLERANCE`], staying), if reached \[s\].
    pub time_to_goal_s: Option<f64>,
    /// Peak absolute wheel torque \[N m\].
    pub peak_torque_nm: f64,
    /// RMS wheel torque over all wheels and steps \[N m\].
    pub rms_torque_nm: f64,
    /// Commands whose hard QP was infeasible (flagged `QP_FALLBACK`: the ECBF fell back).
    pub qp_fallbacks: usize,
}

impl RunMetrics {
    /// The metrics of `trace` for a run towards `goal` with tilt bound `tilt_bound` \[rad\].
    pub fn of(trace: &RunTrace, period: f64, goal: [f64; 2], tilt_bound: f64) -> Self {
        let mut acc = MetricsAccumulator::new(period, goal, GOAL_TOLERANCE);
        for (truth, reference) in trace.scored_pairs() {
            acc.add(truth, &reference);
        }
        let inside = trace.truth.iter().filter(|t| tilt(&t.q) <= tilt_bound).count();
        let steps = trace.truth.len();
        let fraction = if steps == 0 { 0.0 } else { inside as f64 / steps as f64 };
        let span = trace.truth.first().map_or(0.0, |t| trace.end_time() - t.header.sim_time);
        Self {
            metrics: acc.criteria(),
            max_tilt_rad: acc.max_tilt(),
            tilt_bound_rad: tilt_bound,
            time_inside_bound_s: fraction * span,
            fraction_inside_bound: fraction,
            time_to_goal_s: acc.time_to_goal(),
            peak_torque_nm: acc.peak_torque(),
            rms_torque_nm: acc.rms_torque(),
            qp_fallbacks: trace.commands_flagged(command_flags::QP_FALLBACK),
        }
    }

    /// Whether the tilt never left the bound.
    pub fn stayed_inside(&self) -> bool {
        self.max_tilt_rad <= self.tilt_bound_rad
    }
}

/// Tilt from vertical of a configuration `q = [x, y, phi_x, phi_y, phi_z]` \[rad\], as the
/// metrics define it.
pub fn tilt(q: &[f64; 5]) -> f64 {
    q[2].hypot(q[3])
}
