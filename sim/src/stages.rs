//! Each component as a pure function of its input samples (components with declared inputs and
//! outputs, see `docs/architecture.md`). The in-process runner and the co-simulation's processes
//! both call these, which is what makes their samples bit-identical.
//!
//! Step `k` of the lockstep: the [`Tick`] carries the command approved for step `k - 1`; the
//! plant integrates it (for `k > 0`) and publishes measurement and truth of step `k`; the
//! estimator turns the measurement into the estimate of step `k`; the planner publishes the
//! reference of step `k` on the tick; the controller answers with the command of step `k`.

use crate::obstacles::NearestObstacles;
use crate::reference::ReferenceSource;
use crate::scenario::Scenario;
use controller::io::{Disc, HalfPlane};
use controller::safety::TiltFilter;
use controller::{Controller, ControllerConfig, Law};
use estimator::Estimator;
use model::eom::{Dynamics, State, Terms};
use model::planar::{PlanarModel, Plane};
use nalgebra::{Vector3, Vector5};
use plant::{Plant, PlantConfig};
use samples::{
    Command, Estimate, Header, InstanceId, Measurement, PlannerTiming, PlantTruth, Reference, Tick,
};

/// A stage could not produce its output.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The plant refused the command or diverged.
    #[error("plant: {0}")]
    Plant(#[from] plant::PlantError),
    /// The estimator refused its input.
    #[error("estimator: {0}")]
    Estimator(#[from] estimator::EstimatorError),
    /// The controller refused its input.
    #[error("controller: {0}")]
    Controller(#[from] controller::ControlError),
    /// The planner could not plan.
    #[error("planner: {0}")]
    Planner(String),
    /// A fault injected by the scenario (`[[faults]]`, kind `error`).
    #[error("injected fault: the controller's step fails")]
    Injected,
    /// A controller hosted from outside the built-in laws failed its step (its own error).
    #[error("{0}")]
    Hosted(Box<dyn std::error::Error + Send + Sync>),
    /// An FMU component failed a call (the message names the FMU, the call and the step).
    #[error("{0}")]
    Fmu(String),
    /// A sample arrived for the wrong step.
    #[error("expected step {expected}, got {got}")]
    OutOfStep {
        /// The step the stage expected.
        expected: u64,
        /// The step it received.
        got: u64,
    },
}

/// The header of a sample of step `step`.
pub fn header(step: u64, period: f64, sender: InstanceId) -> Header {
    Header { step, sim_time: step as f64 * period, sender }
}

/// The plant: tick in, measurement and truth out.
#[derive(Clone, Debug)]
pub struct PlantStage {
    plant: Plant,
    period: f64,
}

impl PlantStage {
    /// The plant of a scenario at its initial state.
    pub fn new(scenario: &Scenario) -> Result<Self, StageError> {
        let plant =
            Plant::new(&scenario.params, scenario.plant.clone(), scenario.control_period_s)?;
        Ok(Self { plant, period: scenario.control_period_s })
    }

    /// Step `k`: integrates the tick's command over `[t_{k-1}, t_k]` (for `k > 0`) and returns
    /// the measurement and the truth at `t_k`.
    pub fn on_tick(&mut self, tick: &Tick) -> Result<(Measurement, PlantTruth), StageError> {
        let k = tick.header.step;
        if k != self.plant.step_count() + u64::from(k > 0) {
            return Err(StageError::OutOfStep { expected: self.plant.step_count() + 1, got: k });
        }
        if k > 0 {
            self.plant.step(&tick.tau_v)?;
        }
        let h = header(k, self.period, InstanceId::PLANT);
        let applied = if k > 0 { tick.tau_v } else { [0.0; 3] };
        let measurement =
            Measurement { header: h, y: self.plant.measurement(), applied_tau_v: applied };
        let truth = self.truth(h, &applied);
        Ok((measurement, truth))
    }

    fn truth(&self, h: Header, applied: &[f64; 3]) -> PlantTruth {
        let p = &self.plant;
        let (tau, push) = (p.last_wheel_torques(), p.last_push());
        let energy = p.energy();
        let sampled =
            TrueState { state: p.state(), terms: p.terms(), tau: &tau, push: &push, energy };
        truth(h, p.dynamics(), p.config(), &sampled, p.time(), applied)
    }
}

/// What a plant reports of the end of a step: the state, the wheel torques and push it held,
/// and its energy.
#[derive(Clone, Copy, Debug)]
pub struct TrueState<'a> {
    /// `[q, q']` at the step's end.
    pub state: &'a State,
    /// `M`, `N` and `J` at `state` ([`Dynamics::terms`]).
    pub terms: &'a Terms,
    /// Wheel torques applied over the step \[N m\].
    pub tau: &'a Vector3<f64>,
    /// Push force (world axes) at the step's end \[N\].
    pub push: &'a Vector3<f64>,
    /// Total mechanical energy (Eq. 5-7) \[J\].
    pub energy: f64,
}

/// The truth sample of a plant's state at time `t`: with the total disturbance of each plane
/// that the scenario's model (`dynamics`, the pushes and friction of `config`) gives at that
/// state, as the ESO defines it (`q'' - g u`, Eq. 9 and the planar models).
pub fn truth(
    h: Header,
    dynamics: &Dynamics,
    config: &PlantConfig,
    sampled: &TrueState,
    t: f64,
    applied: &[f64; 3],
) -> PlantTruth {
    let state = sampled.state;
    let f_ext = plant::generalized_disturbance(dynamics, config, state, t);
    let qdd: Vector5<f64> = sampled.terms.acceleration(sampled.tau, &f_ext);
    // Total disturbance of each plane as the ESO defines it: q'' - g u, with g = M^-1 J of
    // the plane at the true tilt.
    let plane_f = |plane, ip: usize, it: usize, u: f64| {
        let g = PlanarModel::at(dynamics.params(), plane, state.q[it], state.dq[it]).input_gain();
        [qdd[ip] - g[0] * u, qdd[it] - g[1] * u]
    };
    let [fx, fpy] = plane_f(Plane::Xz, 0, 3, applied[1]);
    let [fy, fpx] = plane_f(Plane::Yz, 1, 2, applied[0]);
    PlantTruth {
        header: h,
        q: state.q.into(),
        dq: state.dq.into(),
        tau: (*sampled.tau).into(),
        push: (*sampled.push).into(),
        energy: sampled.energy,
        disturbance: [fx, fpy, fy, fpx],
    }
}

/// The estimator: measurement in, estimate out.
#[derive(Clone, Debug)]
pub struct EstimatorStage {
    estimator: Estimator,
    period: f64,
}

impl EstimatorStage {
    /// The estimator of a scenario.
    pub fn new(scenario: &Scenario) -> Result<Self, StageError> {
        let estimator =
            Estimator::new(&scenario.params, &scenario.estimator, scenario.control_period_s)?;
        Ok(Self { estimator, period: scenario.control_period_s })
    }

    /// The estimate of the measurement's step.
    pub fn on_measurement(&mut self, m: &Measurement) -> Result<Estimate, StageError> {
        let out = self.estimator.step(&m.y, &m.applied_tau_v)?;
        Ok(Estimate {
            header: header(m.header.step, self.period, InstanceId::ESTIMATOR),
            q: out.q,
            dq: out.dq,
            disturbance: out.disturbance,
        })
    }
}

/// The planner: tick in, reference out (the plan itself is made once, at construction).
#[derive(Clone, Debug)]
pub struct PlannerStage {
    source: ReferenceSource,
    /// The online replanner (`[planner] replan = true`), which replaces the static plan.
    replanner: Option<planner::replan::Replanner>,
    obstacles: Option<NearestObstacles>,
    period: f64,
    /// The wall-clock timings of the replanning cycles run since [`Self::take_timings`].
    timings: Vec<PlannerTiming>,
}

impl PlannerStage {
    /// Plans the scenario's reference.
    pub fn new(scenario: &Scenario) -> Result<Self, StageError> {
        Self::with_source(ReferenceSource::plan(scenario)?, scenario)
    }

    /// A planner stage publishing an already planned reference of `scenario`, with the
    /// nearest of the scenario's obstacles and movers as half-planes ([`crate::obstacles`]),
    /// replanned online around that plan when the scenario asks for it (`[planner] replan`;
    /// the planner process's handed-over plan replans exactly as the supervisor's own).
    pub fn with_source(source: ReferenceSource, scenario: &Scenario) -> Result<Self, StageError> {
        let obstacles = scenario.planner.as_ref().and_then(|p| {
            // A validated scenario's obstacles are valid polygons.
            let polygons = p.polygons().unwrap_or_default();
            (!polygons.is_empty() || !p.movers.is_empty()).then(|| {
                NearestObstacles::new(&scenario.params, polygons, p.footprint_radius)
                    .with_movers(p.movers.clone(), p.map)
            })
        });
        let replanner = match (&scenario.planner, source.trajectory()) {
            (Some(p), Some(route)) if p.replan => Some(
                planner::replan::Replanner::new(p, route, scenario.control_period_s)
                    .map_err(|e| StageError::Planner(e.to_string()))?,
            ),
            _ => None,
        };
        let period = scenario.control_period_s;
        Ok(Self { source, replanner, obstacles, period, timings: Vec::new() })
    }

    /// The reference source (for viewers: obstacles, tree, waypoints).
    pub fn source(&self) -> &ReferenceSource {
        &self.source
    }

    /// The reference of the tick's step.
    pub fn on_tick(&mut self, tick: &Tick) -> Reference {
        self.at_step(tick.header.step)
    }

    /// The replanner's counts so far, if the run replans.
    pub fn replan_counts(&self) -> Option<planner::replan::ReplanCounts> {
        self.replanner.as_ref().map(planner::replan::Replanner::counts)
    }

    /// The wall-clock timings of the replanning cycles the steps since the last call ran, in
    /// cycle order, stamped as the planner's (none without replanning).
    pub fn take_timings(&mut self) -> Vec<PlannerTiming> {
        std::mem::take(&mut self.timings)
    }

    /// The reference of step `k` (it depends on nothing but `k`: the replanner's cycles run on
    /// simulated time only; their solve times go to [`Self::take_timings`], never into it).
    pub fn at_step(&mut self, k: u64) -> Reference {
        let (period, timings) = (self.period, &mut self.timings);
        let r = match &mut self.replanner {
            Some(replanner) => {
                let per_cycle = replanner.steps_per_cycle();
                let sample = replanner.at_step_timed(k, period, |cycle, solve| {
                    timings.push(PlannerTiming {
                        header: header(cycle * per_cycle, period, InstanceId::PLANNER),
                        cycle,
                        solve_ns: solve.as_nanos() as u64,
                    });
                });
                crate::reference::of_sample(&sample)
            }
            None => self.source.at(k as f64 * period),
        };
        let mut reference = Reference {
            header: header(k, self.period, InstanceId::PLANNER),
            q: r.q,
            dq: r.dq,
            ddq: r.ddq,
            tau_ff: r.tau_ff,
            ..Reference::default()
        };
        if let Some(obstacles) = &self.obstacles {
            let p_f = obstacles.flat_output([r.q[0], r.q[1]], r.q[3], r.q[2]);
            let (rows, discs, count) = obstacles.at(p_f, reference.header.sim_time);
            reference.obstacle_count = count as u64;
            for (i, row) in rows.iter().enumerate() {
                reference.obstacle_normal[2 * i..2 * i + 2].copy_from_slice(&row.normal);
                reference.obstacle_offset[i] = row.offset;
                reference.obstacle_speed[i] = row.speed;
            }
            reference.obstacle_disc = Disc::values_of(&discs);
        }
        reference
    }
}

/// Converts bus samples into the controller's inputs.
pub fn controller_inputs(
    e: &Estimate,
    r: &Reference,
) -> (controller::Estimate, controller::Reference) {
    let (obstacles, obstacle_count) = HalfPlane::rows_of(
        r.obstacle_count,
        &r.obstacle_normal,
        &r.obstacle_offset,
        &r.obstacle_speed,
    );
    (
        controller::Estimate { q: e.q, dq: e.dq, disturbance: e.disturbance },
        controller::Reference {
            q: r.q,
            dq: r.dq,
            ddq: r.ddq,
            tau_ff: r.tau_ff,
            obstacles,
            obstacle_count,
            discs: Disc::rows_of(&r.obstacle_disc),
        },
    )
}

/// A controller the in-process runner hosts: a built-in law ([`ControllerStage`]) or one
/// written against the controller protocol (the `ballbot` Python package's `simulate`).
pub trait HostedController {
    /// This instance's id.
    fn instance(&self) -> InstanceId;

    /// Takes over mid-run: internal states start from this estimate, reference and the torque
    /// the plant is holding, so the take-over does not jump.
    fn take_over(
        &mut self,
        e: &Estimate,
        r: &Reference,
        applied: &[f64; 3],
    ) -> Result<(), StageError>;

    /// The command of the estimate's step, with the torque the plant applied over the last
    /// interval.
    fn command(
        &mut self,
        e: &Estimate,
        r: &Reference,
        applied: &[f64; 3],
    ) -> Result<Command, StageError>;
}

impl HostedController for ControllerStage {
    fn instance(&self) -> InstanceId {
        self.instance
    }

    fn take_over(
        &mut self,
        e: &Estimate,
        r: &Reference,
        applied: &[f64; 3],
    ) -> Result<(), StageError> {
        ControllerStage::take_over(self, e, r, applied)
    }

    fn command(
        &mut self,
        e: &Estimate,
        r: &Reference,
        _applied: &[f64; 3],
    ) -> Result<Command, StageError> {
        self.on_inputs(e, r)
    }
}

/// A controller instance: estimate and reference in, command out (through the run's
/// `[safety]` filter when it is on).
#[derive(Clone, Debug)]
pub struct ControllerStage {
    controller: Controller,
    safety: Option<TiltFilter>,
    instance: InstanceId,
    period: f64,
}

impl ControllerStage {
    /// A controller with the scenario's settings and the given law, answering as `instance`.
    pub fn new(scenario: &Scenario, law: Law, instance: InstanceId) -> Result<Self, StageError> {
        let config = ControllerConfig { law, ..scenario.controller.config };
        let mut stage = Self::unfiltered(scenario, law, instance)?;
        stage.safety = TiltFilter::of_run(&scenario.params, &config, &scenario.safety)?;
        Ok(stage)
    }

    /// The same without the run's `[safety]` filter: for a law served by `protocol::serve`,
    /// which applies the filter the admission names to every controller's command itself.
    pub fn unfiltered(
        scenario: &Scenario,
        law: Law,
        instance: InstanceId,
    ) -> Result<Self, StageError> {
        let config = ControllerConfig { law, ..scenario.controller.config };
        let controller = Controller::new(&scenario.params, &config, scenario.control_period_s)?;
        Ok(Self { controller, safety: None, instance, period: scenario.control_period_s })
    }

    /// This instance's id.
    pub fn instance(&self) -> InstanceId {
        self.instance
    }

    /// Whether a step changes what later steps command ([`Controller::carries_state`]; the
    /// run's `[safety]` filter answers each step from that step's inputs alone).
    pub fn carries_state(&self) -> bool {
        self.controller.carries_state()
    }

    /// Initialises internal states (integrators) from the current estimate, so that taking over
    /// mid-run causes no jump beyond what the law itself commands.
    pub fn take_over(
        &mut self,
        e: &Estimate,
        r: &Reference,
        applied: &[f64; 3],
    ) -> Result<(), StageError> {
        let (est, reference) = controller_inputs(e, r);
        Ok(self.controller.reset(&est, &reference, applied)?)
    }

    /// The command of the estimate's step.
    pub fn on_inputs(&mut self, e: &Estimate, r: &Reference) -> Result<Command, StageError> {
        if e.header.step != r.header.step {
            return Err(StageError::OutOfStep { expected: e.header.step, got: r.header.step });
        }
        let (est, reference) = controller_inputs(e, r);
        let c = self.controller.step(&est, &reference)?;
        let mut command = Command {
            header: header(e.header.step, self.period, self.instance),
            tau_v: c.tau_v,
            tau: c.tau,
            nominal_tau_v: c.nominal_tau_v,
            barrier: c.barrier,
            flags: c.flags,
            ..Command::default()
        };
        if let Some(safety) = &mut self.safety {
            let safe = safety.filter_reference_command(&est, &reference, &c.tau_v);
            (command.tau_v, command.tau) = (safe.tau_v, safe.tau);
            command.flags |= safe.flags;
            command.active_rows = safe.rows.mask;
            command.obstacle_multiplier = safe.rows.obstacle_multiplier;
            command.obstacle_margin = safe.rows.obstacle_margin;
        }
        Ok(command)
    }
}
