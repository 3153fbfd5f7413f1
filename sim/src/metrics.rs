//! Tracking metrics (paper Section 4): ISE, ITSE, IAE and ITAE per output, and the run summary.

use bus::samples::{PlantTruth, Reference};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Names of the five outputs, in `q` order.
pub const OUTPUTS: [&str; 5] = ["x", "y", "phi_x", "phi_y", "phi_z"];

/// The four integral criteria of one output's error `e = q - q_r` (rectangle rule on the
/// step grid: `sum_k e_k^2 dt`, ...).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Criteria {
    /// `int e^2 dt`.
    pub ise: f64,
    /// `int t e^2 dt`.
    pub itse: f64,
    /// `int |e| dt`.
    pub iae: f64,
    /// `int t |e| dt`.
    pub itae: f64,
}

/// Accumulates the criteria and the run's extremes step by step.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    period: f64,
    goal: [f64; 2],
    goal_tolerance: f64,
    criteria: [Criteria; 5],
    max_tilt: f64,
    arrived_at: Option<f64>,
    peak_torque: f64,
    torque_square_sum: f64,
    samples: u64,
}

impl MetricsAccumulator {
    /// Metrics for a run with this control period, goal position and arrival tolerance.
    pub fn new(period: f64, goal: [f64; 2], goal_tolerance: f64) -> Self {
        Self {
            period,
            goal,
            goal_tolerance,
            criteria: [Criteria::default(); 5],
            max_tilt: 0.0,
            arrived_at: None,
            peak_torque: 0.0,
            torque_square_sum: 0.0,
            samples: 0,
        }
    }

    /// Adds step `k`'s truth and reference.
    pub fn add(&mut self, truth: &PlantTruth, reference: &Reference) {
        let t = truth.header.sim_time;
        for (c, (q, r)) in self.criteria.iter_mut().zip(truth.q.iter().zip(reference.q.iter())) {
            let e = q - r;
            c.ise += e * e * self.period;
            c.itse += t * e * e * self.period;
            c.iae += e.abs() * self.period;
            c.itae += t * e.abs() * self.period;
        }
        self.max_tilt = self.max_tilt.max(truth.q[2].hypot(truth.q[3]));
        let distance = (truth.q[0] - self.goal[0]).hypot(truth.q[1] - self.goal[1]);
        match (distance <= self.goal_tolerance, self.arrived_at) {
            (true, None) => self.arrived_at = Some(t),
            (false, Some(_)) => self.arrived_at = None,
            _ => {}
        }
        for tau in truth.tau {
            self.peak_torque = self.peak_torque.max(tau.abs());
            self.torque_square_sum += tau * tau;
        }
        self.samples += 1;
    }

    /// The criteria per output name.
    pub fn criteria(&self) -> BTreeMap<String, Criteria> {
        OUTPUTS.iter().map(|n| n.to_string()).zip(self.criteria).collect()
    }

    /// Largest tilt from vertical `sqrt(phi_x^2 + phi_y^2)` \[rad\].
    pub fn max_tilt(&self) -> f64 {
        self.max_tilt
    }

    /// First time after which the ball stayed within the tolerance of the goal \[s\].
    pub fn time_to_goal(&self) -> Option<f64> {
        self.arrived_at
    }

    /// Peak absolute wheel torque \[N m\].
    pub fn peak_torque(&self) -> f64 {
        self.peak_torque
    }

    /// RMS wheel torque over all wheels and steps \[N m\].
    pub fn rms_torque(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            (self.torque_square_sum / (3 * self.samples) as f64).sqrt()
        }
    }
}

/// What a run reports at its end (`summary.json`; the key names are an interface).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Controller law that started the run.
    pub controller: String,
    /// Lockstep steps completed.
    pub steps: u64,
    /// Simulated time \[s\].
    pub sim_time_s: f64,
    /// Wall time \[s\].
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s`.
    pub real_time_factor: f64,
    /// Steps whose command missed its deadline.
    pub deadline_misses: u64,
    /// Refused commands, component faults and fallbacks.
    pub faults: u64,
    /// Largest tilt \[rad\].
    pub max_tilt_rad: f64,
    /// Arrival time at the goal (within 5 cm, staying), if reached \[s\].
    pub time_to_goal_s: Option<f64>,
    /// Peak wheel torque \[N m\].
    pub peak_torque_nm: f64,
    /// RMS wheel torque \[N m\].
    pub rms_torque_nm: f64,
    /// Criteria per output.
    pub metrics: BTreeMap<String, Criteria>,
}
