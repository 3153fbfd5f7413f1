//! A push towards the nearest obstacle at a run's closest approach: the experiment behind the
//! README's "Obstacles in the loop" figures (computed by `ballbot results`) and
//! `cli/tests/obstacle_barrier.rs`. The run without a push finds where the ball comes closest
//! to an obstacle ([`Approach`]); the push ([`Approach::push`]) acts on the body for
//! [`PUSH_DURATION`] s towards that obstacle and ends there; [`Pushed`] is the pushed run with
//! what it leaves at the push's end: the ball's speed towards the nearest obstacle and its
//! clearance, against the distance that braking within the tilt bound needs
//! ([`braking_distance`]).

use anyhow::{Result, anyhow};
use bus::samples::PlantTruth;
use model::Params;
use model::flat::FlatMaps;
use model::planar::Plane;
use planner::geometry::{ConvexPolygon, distance};
use plant::Push;
use report::RunTrace;
use sim::Scenario;
use sim::lockstep::run_in_process;
use sim::metrics::Summary;

/// How long the push acts \[s\].
pub const PUSH_DURATION: f64 = 0.1;
/// Height of the push's point on the body above the ball's centre \[m\].
pub const PUSH_HEIGHT: f64 = 0.5;

/// The ball's nearest obstacle at one moment: the direction to it and the clearance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// Unit vector in the ground plane from the ball's centre towards the obstacle's closest
    /// point.
    pub towards: [f64; 2],
    /// Ball centre to the obstacle, the footprint radius subtracted \[m\].
    pub clearance_m: f64,
}

impl Nearest {
    /// The nearest of `polygons` (the scenario's, not inflated) to the ball of `truth`, for a
    /// robot of footprint radius `footprint`; `None` without obstacles.
    pub fn of(truth: &PlantTruth, polygons: &[ConvexPolygon], footprint: f64) -> Option<Self> {
        let ball = [truth.q[0], truth.q[1]];
        let (d, b) = polygons
            .iter()
            .map(|p| p.closest_point(ball))
            .map(|b| (distance(b, ball), b))
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let towards = [(b[0] - ball[0]) / d, (b[1] - ball[1]) / d];
        Some(Self { towards, clearance_m: d - footprint })
    }

    /// The speed of the ball of `truth` towards the obstacle \[m/s\].
    pub fn speed_towards(&self, truth: &PlantTruth) -> f64 {
        truth.dq[0] * self.towards[0] + truth.dq[1] * self.towards[1]
    }
}

/// The closest approach of a run to an obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    /// When \[s\].
    pub time_s: f64,
    /// The obstacle then.
    pub nearest: Nearest,
}

/// The scenario's obstacles (not inflated) and footprint radius.
fn obstacles(scenario: &Scenario) -> Result<(Vec<ConvexPolygon>, f64)> {
    let config = scenario
        .planner
        .as_ref()
        .ok_or_else(|| anyhow!("scenario {} has no planner", scenario.name))?;
    let polygons = config.polygons().map_err(|e| anyhow!("scenario {}: {e}", scenario.name))?;
    if polygons.is_empty() {
        return Err(anyhow!("scenario {} has no obstacles", scenario.name));
    }
    Ok((polygons, config.footprint_radius))
}

impl Approach {
    /// The closest approach of `trace`, a run of `scenario`.
    pub fn in_trace(scenario: &Scenario, trace: &RunTrace) -> Result<Self> {
        let (polygons, footprint) = obstacles(scenario)?;
        trace
            .truth
            .iter()
            .filter_map(|t| Nearest::of(t, &polygons, footprint).map(|n| (t.header.sim_time, n)))
            .min_by(|a, b| a.1.clearance_m.total_cmp(&b.1.clearance_m))
            .map(|(time_s, nearest)| Self { time_s, nearest })
            .ok_or_else(|| anyhow!("the run of {} has no steps", scenario.name))
    }

    /// The closest approach of a run of `scenario` in process, and the run's summary.
    pub fn of_run(scenario: &Scenario) -> Result<(Self, Summary)> {
        let mut trace = RunTrace::new();
        let summary = run_in_process(scenario, &mut trace)?;
        Ok((Self::in_trace(scenario, &trace)?, summary))
    }

    /// A push of `force` \[N\] on the body towards the obstacle for [`PUSH_DURATION`], ending
    /// at the closest approach.
    pub fn push(&self, force: f64) -> Push {
        let [x, y] = self.nearest.towards;
        Push {
            force: [force * x, force * y, 0.0],
            height: PUSH_HEIGHT,
            start: self.time_s - PUSH_DURATION,
            duration: PUSH_DURATION,
        }
    }
}

/// A run pushed at a closest approach and what the push left.
#[derive(Clone, Debug)]
pub struct Pushed {
    /// The run's summary.
    pub summary: Summary,
    /// Every sample of the run.
    pub trace: RunTrace,
    /// The ball's speed towards its nearest obstacle at the push's end \[m/s\].
    pub speed_m_s: f64,
    /// Its clearance then \[m\].
    pub clearance_m: f64,
}

impl Pushed {
    /// `scenario` (its law and `[safety] filter` set) run in process with the push of `force`
    /// \[N\] ending at `approach` (found on a run of the same scenario).
    pub fn run(scenario: &Scenario, approach: &Approach, force: f64) -> Result<Self> {
        let (polygons, footprint) = obstacles(scenario)?;
        let mut pushed = scenario.clone();
        pushed.plant.pushes = vec![approach.push(force)];
        let mut trace = RunTrace::new();
        let summary = run_in_process(&pushed, &mut trace)?;
        let end = trace
            .truth
            .iter()
            .find(|t| t.header.sim_time >= approach.time_s - 1e-9)
            .ok_or_else(|| anyhow!("the pushed run ends before the push does"))?;
        let nearest = Nearest::of(end, &polygons, footprint)
            .ok_or_else(|| anyhow!("scenario {} has no obstacles", scenario.name))?;
        Ok(Self {
            speed_m_s: nearest.speed_towards(end),
            clearance_m: nearest.clearance_m,
            summary,
            trace,
        })
    }
}

/// The largest deceleration of the robot with its tilt inside `theta_max`: `g_eff theta_max`,
/// `g_eff = g l m_a / S1` the flat output's acceleration per radian of tilt (Eq. 84, 91; 7.58
/// m/s^2 for the paper's robot), the smaller of the two planes' \[m/s^2\].
pub fn braking_deceleration(params: &Params, theta_max: f64) -> f64 {
    let g_eff = |plane| {
        let maps = FlatMaps::new(params, plane);
        maps.mgl / maps.s1
    };
    g_eff(Plane::Xz).min(g_eff(Plane::Yz)) * theta_max
}

/// The distance the robot needs to stop from `speed` \[m/s\] braking at
/// [`braking_deceleration`]: `v^2 / (2 g_eff theta_max)` \[m\].
pub fn braking_distance(params: &Params, theta_max: f64, speed: f64) -> f64 {
    speed * speed / (2.0 * braking_deceleration(params, theta_max))
}
