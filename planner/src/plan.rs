//! The planner's entry point: a validated configuration in, a certified dense reference out.

use crate::algorithm2::{Algorithm2, algorithm2};
use crate::config::{ConfigError, PlanMode, PlannerConfig};
use crate::corridor::{CorridorSolution, corridor_plan};
use crate::flat_chain::PlaneConsts;
use crate::geometry::{ConvexPolygon, Point};
use crate::lp::{AxisBoundary, Problem};
use crate::rrt::{Tree, Workspace, path_length, rrt_star, shortcut};
use crate::search::{Certificate, Found, SearchError, algorithm1, rest_to_rest_allowance};
use crate::sides::{Side, side_paths};
use crate::trajectory::{Piece, Trajectory};
use model::Params;
use model::planar::Plane;
use serde::Serialize;

/// Why planning failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The configuration was rejected.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The robot parameters were rejected.
    #[error("robot parameters: {0}")]
    Params(#[from] model::ParamsError),
    /// The control period is not a positive finite number.
    #[error("control period {0} s must be finite and > 0")]
    ControlPeriod(f64),
    /// The horizon search failed.
    #[error(transparent)]
    Search(#[from] SearchError),
    /// Obstacle mode found no collision-free way round the blocking obstacles.
    #[error(
        "no collision-free side around the obstacles blocking the straight move (start or goal \
         enclosed by them, or another obstacle in the way): use mode = \"rrt\""
    )]
    NoSide,
    /// Every side tried failed.
    #[error("every side around the obstacles failed: {0}")]
    AllSidesFailed(String),
    /// RRT* connected no node to the goal within its iteration budget.
    #[error(
        "RRT* found no path to the goal within rrt.max_iterations = {iterations} (tree of {nodes} nodes)"
    )]
    NoPath {
        /// The budget.
        iterations: usize,
        /// Nodes grown.
        nodes: usize,
    },
    /// The corridor refinement kept changing the grid until its iteration limit.
    #[error("the grid did not settle within {iterations} corridor iterations")]
    GridNotSettled {
        /// The limit.
        iterations: usize,
    },
}

/// One way around the obstacles that obstacle mode tried.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Which side.
    pub side: Side,
    /// The polyline that seeded its corridor.
    pub path: Vec<Point>,
    /// Its certified arrival time \[s\], if it succeeded.
    pub duration_s: Option<f64>,
    /// Why it failed, if it did.
    pub failure: Option<String>,
}

/// A planned reference with its proof of optimality.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// How it was planned.
    pub mode: PlanMode,
    /// The dense reference.
    pub trajectory: Trajectory,
    /// Arrival time `T*` \[s\].
    pub duration_s: f64,
    /// What proves `T*` optimal to the tolerance (in the final corridor when there are
    /// obstacles).
    pub certificate: Certificate,
    /// The control period the dense reference is written at \[s\].
    pub control_period_s: f64,
    /// Obstacle mode: the sides tried (the fastest one is the plan).
    pub candidates: Vec<Candidate>,
    /// Obstacle and RRT modes: arrival time after each corridor iteration \[s\].
    pub corridor_history_s: Vec<f64>,
    /// RRT mode: the search tree.
    pub tree: Option<Tree>,
    /// RRT mode: the raw RRT* path.
    pub raw_path: Option<Vec<Point>>,
    /// RRT mode: the waypoints after shortcutting (the raw path without shortcutting).
    pub waypoints: Option<Vec<Point>>,
    /// RRT mode: the paper's Algorithm 2 through the waypoints, for comparison.
    pub algorithm2: Option<Algorithm2>,
}

/// What `ballbot plan --json` prints: the plan without the dense samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanSummary {
    /// How it was planned.
    pub mode: PlanMode,
    /// Arrival time `T*` \[s\].
    pub duration_s: f64,
    /// Number of dense samples at the control period.
    pub samples: usize,
    /// The control period \[s\].
    pub control_period_s: f64,
    /// What proves `T*` optimal to the tolerance.
    pub certificate: Certificate,
    /// Obstacle mode: the sides tried.
    pub candidates: Vec<Candidate>,
    /// Arrival time after each corridor iteration \[s\].
    pub corridor_history_s: Vec<f64>,
    /// RRT mode: nodes in the tree.
    pub tree_nodes: Option<usize>,
    /// RRT mode: length of the raw RRT* path \[m\].
    pub raw_path_length_m: Option<f64>,
    /// RRT mode: the waypoints.
    pub waypoints: Option<Vec<Point>>,
    /// RRT mode: Algorithm 2's arrival time \[s\].
    pub algorithm2_duration_s: Option<f64>,
    /// RRT mode: how much sooner the joint corridor trajectory arrives than Algorithm 2 \[s\].
    pub time_saved_vs_algorithm2_s: Option<f64>,
}

impl Plan {
    /// Number of dense samples at the control period ([`Trajectory::dense`]).
    pub fn samples(&self) -> usize {
        (self.duration_s / self.control_period_s).ceil() as usize + 1
    }

    /// The dense reference at the control period as CSV.
    pub fn to_csv(&self) -> String {
        self.trajectory.to_csv(self.control_period_s)
    }

    /// The plan's figures, for printing or JSON.
    pub fn summary(&self) -> PlanSummary {
        let alg2 = self.algorithm2.as_ref().map(|a| a.duration_s);
        PlanSummary {
            mode: self.mode,
            duration_s: self.duration_s,
            samples: self.samples(),
            control_period_s: self.control_period_s,
            certificate: self.certificate.clone(),
            candidates: self.candidates.clone(),
            corridor_history_s: self.corridor_history_s.clone(),
            tree_nodes: self.tree.as_ref().map(|t| t.nodes.len()),
            raw_path_length_m: self.raw_path.as_deref().map(path_length),
            waypoints: self.waypoints.clone(),
            algorithm2_duration_s: alg2,
            time_saved_vs_algorithm2_s: alg2.map(|a| a - self.duration_s),
        }
    }
}

/// The data every mode shares: validated configuration, plane constants, obstacle polygons.
pub(crate) struct Context<'a> {
    pub config: &'a PlannerConfig,
    pub planes: [PlaneConsts; 2],
    pub polygons: Vec<ConvexPolygon>,
}

impl Context<'_> {
    /// The problem on `segments` steps between two boundary states, without obstacles.
    pub fn problem(
        &self,
        segments: usize,
        start: [AxisBoundary; 2],
        end: [AxisBoundary; 2],
    ) -> Problem {
        let b = self.config.free_bounds();
        Problem {
            planes: self.planes,
            segments,
            start,
            end,
            phi_max: self.config.phi_max,
            v_max: self.config.v_max,
            bounds: [[b.x_min, b.x_max], [b.y_min, b.y_max]],
            halfplanes: Vec::new(),
        }
    }

    /// A starting horizon for a rest-to-rest search along a path: its speed-limited time plus
    /// the time a move from rest to rest takes beyond that ([`rest_to_rest_allowance`]).
    pub fn guess(&self, path: &[Point]) -> f64 {
        let linf: f64 =
            path.windows(2).map(|w| (w[1][0] - w[0][0]).abs().max((w[1][1] - w[0][1]).abs())).sum();
        let (v_max, phi_max) = (self.config.v_max, self.config.phi_max);
        let allowance = self.planes.map(|k| rest_to_rest_allowance(&k, v_max, phi_max));
        linf / v_max + allowance[0].max(allowance[1])
    }

    /// The trajectory of one search result.
    pub fn trajectory(&self, found: &Found) -> Trajectory {
        let piece = Piece { start_s: 0.0, step_s: found.step_s, axes: found.axes.clone() };
        Trajectory::new(self.planes, vec![piece])
    }
}

/// Boundary states of both axes from a position and a velocity.
pub(crate) fn boundary(pos: Point, vel: Point) -> [AxisBoundary; 2] {
    std::array::from_fn(|a| AxisBoundary { pos: pos[a], vel: vel[a] })
}

/// Plans the configured move for a robot with parameters `params`; the dense reference is
/// produced at `control_period` seconds.
pub fn plan(
    config: &PlannerConfig,
    params: &Params,
    control_period: f64,
) -> Result<Plan, PlanError> {
    config.validate()?;
    params.validate()?;
    if !(control_period.is_finite() && control_period > 0.0) {
        return Err(PlanError::ControlPeriod(control_period));
    }
    let ctx = Context {
        config,
        planes: [PlaneConsts::new(params, Plane::Xz), PlaneConsts::new(params, Plane::Yz)],
        polygons: config.polygons()?,
    };
    let mut plan = match config.mode {
        PlanMode::Direct => direct(&ctx)?,
        PlanMode::Obstacle => around_obstacles(&ctx)?,
        PlanMode::Rrt => through_rrt(&ctx)?,
    };
    plan.control_period_s = control_period;
    Ok(plan)
}

/// A plan from one search result, with no route details yet.
fn plan_of(ctx: &Context, found: Found) -> Plan {
    Plan {
        mode: ctx.config.mode,
        trajectory: ctx.trajectory(&found),
        duration_s: found.horizon,
        certificate: found.proof().clone(),
        control_period_s: 0.0,
        candidates: Vec::new(),
        corridor_history_s: Vec::new(),
        tree: None,
        raw_path: None,
        waypoints: None,
        algorithm2: None,
    }
}

/// Scenario 1: Algorithm 1 straight from start to goal.
fn direct(ctx: &Context) -> Result<Plan, PlanError> {
    let cfg = ctx.config;
    let start = boundary(cfg.start, cfg.start_velocity);
    let end = boundary(cfg.goal, cfg.goal_velocity);
    let found = algorithm1(
        |n| ctx.problem(n, start, end),
        cfg.samples,
        cfg.sample_time,
        ctx.guess(&[cfg.start, cfg.goal]),
        cfg.tolerance,
    )?;
    Ok(plan_of(ctx, found))
}

/// Scenario 2: every side around the blocking obstacles, each refined to its own certified
/// optimum; the fastest is the plan.
fn around_obstacles(ctx: &Context) -> Result<Plan, PlanError> {
    let cfg = ctx.config;
    let sides = side_paths(cfg.start, cfg.goal, &ctx.polygons, cfg.obstacle_clearance());
    if sides.is_empty() {
        return Err(PlanError::NoSide);
    }
    let mut candidates = Vec::new();
    let mut best: Option<(CorridorSolution, usize)> = None;
    for (i, side) in sides.into_iter().enumerate() {
        let outcome = corridor_plan(ctx, &side.path);
        let (duration_s, failure) = match &outcome {
            Ok(sol) => (Some(sol.found.horizon), None),
            Err(e) => (None, Some(e.to_string())),
        };
        candidates.push(Candidate { side: side.side, path: side.path, duration_s, failure });
        if let Ok(sol) = outcome
            && best.as_ref().is_none_or(|(b, _)| sol.found.horizon < b.found.horizon)
        {
            best = Some((sol, i));
        }
    }
    let Some((sol, _)) = best else {
        let why: Vec<String> = candidates.iter().filter_map(|c| c.failure.clone()).collect();
        return Err(PlanError::AllSidesFailed(why.join("; ")));
    };
    let mut plan = plan_of(ctx, sol.found);
    plan.candidates = candidates;
    plan.corridor_history_s = sol.history_s;
    Ok(plan)
}

/// Scenario 3: RRT* waypoints, shortcut, then the joint corridor trajectory (the plan) and the
/// paper's Algorithm 2 for comparison, planned concurrently.
fn through_rrt(ctx: &Context) -> Result<Plan, PlanError> {
    let cfg = ctx.config;
    let ws = Workspace {
        polygons: &ctx.polygons,
        radius: cfg.obstacle_clearance(),
        bounds: cfg.free_bounds(),
    };
    let found = rrt_star(cfg.start, cfg.goal, &ws, &cfg.rrt).map_err(|tree| PlanError::NoPath {
        iterations: cfg.rrt.max_iterations,
        nodes: tree.nodes.len(),
    })?;
    let waypoints = if cfg.rrt.shortcut { shortcut(&found.path, &ws) } else { found.path.clone() };
    // The two plans through the waypoints are independent: one thread each.
    let (joint, alg2) = std::thread::scope(|scope| {
        let wp = &waypoints;
        let alg2 = scope.spawn(move || algorithm2(ctx, wp));
        let joint = corridor_plan(ctx, wp);
        (joint, alg2.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    });
    let (joint, alg2) = (joint?, alg2?);
    let mut plan = plan_of(ctx, joint.found);
    plan.corridor_history_s = joint.history_s;
    plan.tree = Some(found.tree);
    plan.raw_path = Some(found.path);
    plan.waypoints = Some(waypoints);
    plan.algorithm2 = Some(alg2);
    Ok(plan)
}
