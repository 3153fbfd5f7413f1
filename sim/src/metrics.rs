//! Tracking metrics (paper Section 4): ISE, ITSE, IAE and ITAE per output, and the run summary.

use planner::config::MapBounds;
use planner::geometry::{ConvexPolygon, distance};
use planner::movers::MoverSpec;
use samples::{PlantTruth, Reference};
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
    /// `int t e^2 dt`, `t` the simulated time in seconds.
    pub itse: f64,
    /// `int |e| dt`.
    pub iae: f64,
    /// `int t |e| dt`, `t` in seconds.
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
    reached_at: Option<f64>,
    peak_torque: f64,
    torque_square_sum: f64,
    samples: u64,
    obstacles: Clearance,
}

/// The obstacles and movers a run's ball must keep clear of and the closest it came.
#[derive(Clone, Debug, Default)]
struct Clearance {
    polygons: Vec<ConvexPolygon>,
    movers: Vec<MoverSpec>,
    map: MapBounds,
    footprint: f64,
    least: Option<f64>,
}

impl Clearance {
    /// The clearances of the ball at `ball` at time `t`: from each obstacle and each mover's
    /// disc, the footprint subtracted \[m\].
    fn of(&self, ball: [f64; 2], t: f64) -> impl Iterator<Item = f64> + '_ {
        let obstacles = self.polygons.iter().map(move |p| p.distance(ball));
        let movers =
            self.movers.iter().map(move |m| distance(m.at(t, &self.map).centre, ball) - m.radius);
        obstacles.chain(movers).map(|d| d - self.footprint)
    }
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
            reached_at: None,
            peak_torque: 0.0,
            torque_square_sum: 0.0,
            samples: 0,
            obstacles: Clearance::default(),
        }
    }

    /// The metrics of a run of `scenario` whose reference comes to rest at `goal`, arriving
    /// within `goal_tolerance`: with the clearance from the scenario's obstacles.
    pub fn of_scenario(scenario: &crate::Scenario, goal: [f64; 2], goal_tolerance: f64) -> Self {
        let metrics = Self::new(scenario.control_period_s, goal, goal_tolerance);
        match &scenario.planner {
            // A validated scenario's obstacles are valid polygons.
            Some(p) => metrics
                .with_obstacles(p.polygons().unwrap_or_default(), p.footprint_radius)
                .with_movers(p.movers.clone(), p.map),
            None => metrics,
        }
    }

    /// The same, also measuring the clearance from `obstacles` (the scenario's, not inflated)
    /// of a robot of footprint radius `footprint` \[m\].
    pub fn with_obstacles(mut self, obstacles: Vec<ConvexPolygon>, footprint: f64) -> Self {
        self.obstacles.polygons = obstacles;
        self.obstacles.footprint = footprint;
        self
    }

    /// The same, also measuring the clearance from the discs of `movers` in the map `map`.
    pub fn with_movers(mut self, movers: Vec<MoverSpec>, map: MapBounds) -> Self {
        self.obstacles.movers = movers;
        self.obstacles.map = map;
        self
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
        if distance <= self.goal_tolerance && self.reached_at.is_none() {
            self.reached_at = Some(t);
        }
        let ball = [truth.q[0], truth.q[1]];
        let least = self
            .obstacles
            .of(ball, t)
            .fold(self.obstacles.least, |least, c| Some(least.map_or(c, |l: f64| l.min(c))));
        self.obstacles.least = least;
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

    /// First time the ball came within the tolerance of the goal, whether or not it stayed
    /// (a robot that has arrived and then steps aside for a person has reached the goal) \[s\].
    pub fn reached_goal(&self) -> Option<f64> {
        self.reached_at
    }

    /// The least distance of the ball's centre from an obstacle or a mover's disc, less the
    /// footprint radius (negative: the robot touched it; `-footprint` with the centre inside),
    /// if the run has obstacles or movers \[m\].
    pub fn min_clearance(&self) -> Option<f64> {
        self.obstacles.least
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
    /// First time the ball came within 5 cm of the goal, staying or not, if it did \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reached_goal_s: Option<f64>,
    /// Peak wheel torque \[N m\].
    pub peak_torque_nm: f64,
    /// RMS wheel torque \[N m\].
    pub rms_torque_nm: f64,
    /// Least clearance of the robot from an obstacle or a mover: ball centre to the nearest
    /// obstacle or mover's disc, the footprint radius subtracted (absent without either) \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_clearance_m: Option<f64>,
    /// Criteria per output.
    pub metrics: BTreeMap<String, Criteria>,
    /// How the run ended.
    #[serde(default)]
    pub outcome: Outcome,
    /// Why it ended early (`aborted`, `interrupted`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Where the time to the first step went, when the run got that far (`startup_s` is its
    /// total) \[s\]: a runner fills in its share (`spawn_s`, `joins_s`), `ballbot run` adds
    /// the command's (`launch_s`, `planning_s`, `outputs_s`).
    #[serde(default, flatten, skip_serializing_if = "Option::is_none")]
    pub startup: Option<crate::startup::StartupReport>,
}

/// How a run ended (`summary.json`'s `outcome`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// Every step ran.
    #[default]
    Completed,
    /// The run gave up (a component failed more than `timing.max_restarts` times, the policy
    /// `abort`, a component not ready in time); the summary covers the steps run.
    Aborted,
    /// SIGINT or SIGTERM ended it; the summary covers the steps run.
    Interrupted,
}

#[cfg(test)]
mod tests {
    //! The criteria against closed forms.
    //!
    //! The accumulator's rule: one sample per step at `t_k = k h`, `k = 0..=N` (a run of
    //! `T = N h` has `N + 1` samples, both ends included), each weighted by `h`, so a criterion
    //! is `S = h sum_k f(t_k)` for its integrand `f` (`e^2`, `t e^2`, `|e|`, `t |e|`). Two
    //! bounds on `S - I`, `I = int_0^T f dt`, are checked:
    //!
    //! - for a nondecreasing `f` (all integrands here), `I + h f(0) <= S <= I + h f(T)`;
    //! - for a polynomial `f` of degree <= 3 the Euler-Maclaurin formula is exact:
    //!   `S = I + h (f(0) + f(T)) / 2 + h^2 (f'(T) - f'(0)) / 12`, checked to 1e-9 relative.
    //!
    //! With `h = 1 ms` and `T = 2 s` the first-order term is 2.5e-4 of `I` and the second-order
    //! one 1.25e-7 (ramp ISE), both far above the tolerance, so time in milliseconds (ITSE and
    //! ITAE 1000 times too large), a missing weight `h`, a trapezoid or midpoint rule or a
    //! dropped end sample all fail.

    use super::*;
    use samples::Header;

    const H: f64 = 1e-3;
    const N: u64 = 2000;
    const T: f64 = N as f64 * H;
    /// Each output's error is its scale times the common signal.
    const SCALE: [f64; 5] = [1.0, -2.0, 0.5, -0.25, 3.0];
    /// A reference away from zero: the error is `q - q_r`, not `q`.
    const REFERENCE: [f64; 5] = [1.0, -2.0, 0.1, -0.1, 0.5];

    /// One criterion's integrand: its exact integral over `[0, T]`, and `f` and `f'` at 0, T.
    struct Integrand {
        integral: f64,
        f: [f64; 2],
        df: [f64; 2],
    }

    impl Integrand {
        fn scaled(&self, factor: f64) -> Self {
            let Self { integral, f, df } = self;
            Self {
                integral: integral * factor,
                f: f.map(|v| v * factor),
                df: df.map(|v| v * factor),
            }
        }
    }

    /// The criteria of a run of `N + 1` steps whose output `i` has the error
    /// `SCALE[i] * error(t)`.
    fn accumulate(error: impl Fn(f64) -> f64) -> BTreeMap<String, Criteria> {
        let mut acc = MetricsAccumulator::new(H, [10.0, 10.0], 0.05);
        for k in 0..=N {
            let header =
                Header { step: k, sim_time: k as f64 * H, sender: samples::InstanceId::NONE };
            let reference = Reference { header, q: REFERENCE, ..Reference::default() };
            let q = std::array::from_fn(|i| REFERENCE[i] + SCALE[i] * error(header.sim_time));
            acc.add(&PlantTruth { header, q, ..PlantTruth::default() }, &reference);
        }
        acc.criteria()
    }

    fn check(what: &str, sum: f64, integrand: Integrand) {
        let Integrand { integral, f, df } = integrand;
        let slack = 1e-12 * integral;
        assert!(
            sum >= integral + H * f[0] - slack && sum <= integral + H * f[1] + slack,
            "{what} = {sum} outside [{}, {}] (closed form {integral})",
            integral + H * f[0],
            integral + H * f[1]
        );
        let euler_maclaurin = integral + H * (f[0] + f[1]) / 2.0 + H * H * (df[1] - df[0]) / 12.0;
        assert!(
            (sum - euler_maclaurin).abs() <= 1e-9 * integral,
            "{what} = {sum}, the rectangle rule gives {euler_maclaurin} (closed form {integral})"
        );
    }

    /// Checks every output against the unit signal's integrands (ISE, ITSE, IAE, ITAE order).
    fn check_all(signal: &str, got: &BTreeMap<String, Criteria>, unit: [Integrand; 4]) {
        for (name, s) in OUTPUTS.iter().zip(SCALE) {
            let c = got[*name];
            let sums = [c.ise, c.itse, c.iae, c.itae];
            let factors = [s * s, s * s, s.abs(), s.abs()];
            for (((criterion, sum), factor), integrand) in
                ["ISE", "ITSE", "IAE", "ITAE"].iter().zip(sums).zip(factors).zip(&unit)
            {
                check(&format!("{signal}: {name} {criterion}"), sum, integrand.scaled(factor));
            }
        }
    }

    #[test]
    fn a_constant_error_gives_the_closed_forms() {
        // e = c: ISE = c^2 T, ITSE = c^2 T^2 / 2, IAE = |c| T, ITAE = |c| T^2 / 2.
        let c: f64 = -0.3;
        let (c2, ca) = (c * c, c.abs());
        let unit = [
            Integrand { integral: c2 * T, f: [c2, c2], df: [0.0, 0.0] },
            Integrand { integral: c2 * T * T / 2.0, f: [0.0, c2 * T], df: [c2, c2] },
            Integrand { integral: ca * T, f: [ca, ca], df: [0.0, 0.0] },
            Integrand { integral: ca * T * T / 2.0, f: [0.0, ca * T], df: [ca, ca] },
        ];
        check_all("e = c", &accumulate(|_| c), unit);
    }

    #[test]
    fn a_ramp_error_gives_the_closed_forms() {
        // e = a t: ISE = a^2 T^3 / 3, ITSE = a^2 T^4 / 4, IAE = |a| T^2 / 2, ITAE = |a| T^3 / 3.
        let a: f64 = -0.7;
        let (a2, aa) = (a * a, a.abs());
        let unit = [
            Integrand {
                integral: a2 * T.powi(3) / 3.0,
                f: [0.0, a2 * T * T],
                df: [0.0, 2.0 * a2 * T],
            },
            Integrand {
                integral: a2 * T.powi(4) / 4.0,
                f: [0.0, a2 * T.powi(3)],
                df: [0.0, 3.0 * a2 * T * T],
            },
            Integrand { integral: aa * T * T / 2.0, f: [0.0, aa * T], df: [aa, aa] },
            Integrand {
                integral: aa * T.powi(3) / 3.0,
                f: [0.0, aa * T * T],
                df: [0.0, 2.0 * aa * T],
            },
        ];
        check_all("e = a t", &accumulate(|t| a * t), unit);
    }

    #[test]
    fn the_goal_reached_counts_the_first_arrival_the_time_to_goal_the_last() {
        let mut acc = MetricsAccumulator::new(0.5, [1.0, 0.0], 0.05);
        // At the goal at 0.5 s, stepped aside at 1 s, back at 1.5 s.
        for (k, x) in [0.0, 1.0, 0.8, 1.0].into_iter().enumerate() {
            let header = Header { step: k as u64, sim_time: k as f64 * 0.5, ..Header::default() };
            let truth = PlantTruth { header, q: [x, 0.0, 0.0, 0.0, 0.0], ..PlantTruth::default() };
            acc.add(&truth, &Reference { header, ..Reference::default() });
            let expected = (k >= 1).then_some(0.5);
            assert_eq!(acc.reached_goal(), expected, "step {k}");
        }
        assert_eq!(acc.time_to_goal(), Some(1.5));
    }
}
