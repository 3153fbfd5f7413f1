//! `ballbot node <role>`: the component processes. It runs one stage of [`sim::stages`] as a bus
//! node (one executable serves every role, so `cargo run` needs no other binary).
//!
//! # One wake-up per process and step
//!
//! Each process of the chain sleeps on the input that completes its step, and takes any other
//! input it needs from a subscriber it does not sleep on (a *side input*):
//!
//! ```text
//! plant -Tick, Truth, Measurement k-> estimator -Estimate k-> controller -Command k-> plant
//!   ^ Go (the supervisor, ahead)  planner (polls the ticks) -References ahead--^ (side inputs: Reference k, Tick k)
//! ```
//!
//! Three hops in sequence per step, on the chain's core (`supervisor::affinity`); the plant also
//! wakes on the supervisor's go-aheads, which are usually out long before it needs them
//! ([`supervisor::actuation`]). The reference of a step depends on nothing but the step, so the
//! planner runs ahead of the lockstep, without being woken by the ticks ([`bus::run_ahead`]):
//! every [`PLANNER_POLL`] it takes the ticks that came and publishes every reference up to step
//! `newest tick + PLANNER_LEAD` not published yet (again from the step at which a controller
//! takes over, since that one may have started after they went out). So no process of the
//! lockstep pays for waking it. Tick `k` is always in before estimate `k` (the plant publishes
//! it first); reference `k` almost always is, and when it is not (at the first step, after a
//! swap, or with the lockstep faster than the planner's lead) the controller waits for it, up
//! to the step deadline (after which the step is the supervisor's).
//!
//! # Controllers and the active instance
//!
//! A built-in law runs as a controller of the protocol ([`protocol::serve`]), exactly like a
//! controller a user brings: only the instance a tick names active computes, the others answer
//! idle commands, and an instance that replaces another takes over at its first active step
//! from that step's estimate, reference and applied torque, as the in-process runner's swap does.

use crate::fmi_import::controller::FmuController;
use crate::fmi_import::plant::FmuPlantStage;
use anyhow::{Context, Result, bail};
use bus::samples::{
    Estimate, InstanceId, Measurement, PROTOCOL_VERSION, PlannerTiming, PlantTruth, Reference, Tick,
};
use bus::{
    Bus, BusError, Component, Inputs, Lookahead, Publisher, RunId, Trust, run_ahead, run_node_with,
};
use protocol::{Controller, Input, Join, Output};
use sim::Scenario;
use sim::arbiter::Arbiter;
use sim::faults::{self, FaultRole, InjectedFault};
use sim::gate::CommandCheck;
use sim::plan_handover;
use sim::stages::{ControllerStage, EstimatorStage, PlannerStage, PlantStage, StageError};
use std::io::Read;
use std::path::PathBuf;
use std::time::Duration;
use supervisor::actuation::{Actuation, ActuationBuffers};
use supervisor::affinity;
use supervisor::catch_up::{self, Replayable};
use supervisor::role::{Role, parse_law};

/// Steps the planner publishes ahead of the newest tick (see the module documentation).
pub const PLANNER_LEAD: u64 = 32;

/// How often the planner looks for new ticks: [`PLANNER_LEAD`] steps must take longer, else
/// the controller waits for references (correct, only slower).
pub const PLANNER_POLL: Duration = Duration::from_micros(250);

/// Arguments of `ballbot node` (started by the supervisor, not by users).
#[derive(Debug, Clone, clap::Args)]
pub struct NodeArgs {
    /// The role of this process (plant, estimator, planner, controller).
    #[arg(value_parser = parse_role)]
    pub role: Role,
    /// The scenario file of the run.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run's id (namespaces its services).
    #[arg(long)]
    pub run_id: String,
    /// This process's instance id.
    #[arg(long)]
    pub instance: InstanceId,
    /// Controller law (controller role only; the scenario's when absent).
    #[arg(long, conflicts_with = "fmu")]
    pub law: Option<String>,
    /// A controller FMU's settings as JSON (`plant::FmuConfig`: `path`, `map`, `parameters`;
    /// controller role only).
    #[arg(long)]
    pub fmu: Option<String>,
    /// Replay the catch-up history on stdin before joining (plant: ticks, estimator:
    /// measurements of every earlier step; see `catch_up`).
    #[arg(long, hide = true)]
    pub catch_up: bool,
    /// The history's last measurement is the estimator's first live input: its estimate was
    /// never published (see `catch_up::History`).
    #[arg(long, hide = true, requires = "catch_up")]
    pub last_is_live: bool,
    /// Read the supervisor's planned reference from stdin instead of planning it again
    /// (planner role only; see `sim::plan_handover`).
    #[arg(long, hide = true, conflicts_with = "catch_up")]
    pub plan_on_stdin: bool,
    /// Pin the process to this CPU once it joins the lockstep (see `crate::affinity`).
    #[arg(long, hide = true)]
    pub cpu: Option<usize>,
}

/// A role named on the command line.
fn parse_role(name: &str) -> Result<Role, String> {
    Role::from_name(name)
        .ok_or_else(|| format!("unknown role `{name}` (plant, estimator, planner, controller)"))
}

/// A step of a node process failed.
#[derive(Debug, thiserror::Error)]
pub enum RoleError {
    /// The stage refused its inputs.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// A side input could not be read.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// The scenario's injected faults (`[[faults]]`), as one role's process applies them.
#[derive(Clone, Debug)]
struct Faults {
    role: FaultRole,
    injected: Vec<InjectedFault>,
}

impl Faults {
    fn slow_down(&self, step: u64) {
        faults::slow_down(&self.injected, self.role, step);
    }
}

/// The plant stage as a node: the built-in plant, or an FMU (`[plant] fmu`).
struct PlantNode {
    stage: PlantKind,
    faults: Faults,
}

/// What integrates the plant process's steps.
enum PlantKind {
    /// The built-in plant.
    Native(PlantStage),
    /// The scenario's FMU.
    Fmu(FmuPlantStage),
}

impl PlantKind {
    fn new(scenario: &Scenario) -> Result<Self> {
        Ok(match scenario.plant.fmu {
            None => Self::Native(PlantStage::new(scenario)?),
            Some(_) => Self::Fmu(FmuPlantStage::new(scenario)?),
        })
    }

    fn on_tick(&mut self, tick: &Tick) -> Result<(Measurement, PlantTruth), StageError> {
        match self {
            Self::Native(stage) => stage.on_tick(tick),
            Self::Fmu(stage) => stage.on_tick(tick),
        }
    }
}

/// The estimator stage as a node.
struct EstimatorNode {
    stage: EstimatorStage,
    faults: Faults,
}
/// The planner stage as a node, publishing the wall-clock timing of each replanning cycle it
/// runs beside the references.
struct PlannerNode {
    stage: PlannerStage,
    /// The active controller of the newest tick.
    active: Option<InstanceId>,
    faults: Faults,
    timings: Publisher<PlannerTiming>,
    instance: InstanceId,
}

/// A built-in law as a controller of the protocol, with the scenario's injected faults.
struct BuiltIn {
    stage: ControllerStage,
    injected: Vec<InjectedFault>,
}

/// The tick goes out first (a controller reads it when the step's estimate wakes it), the
/// truth before the measurement: every sample of the step must be out before the chain moves
/// on, so that the supervisor, which takes a step's samples as it finds them (and under
/// `--realtime` wakes only on the command), never finds the command before the truth.
impl Component for PlantNode {
    type Inputs = Actuation;
    type Outputs = (Tick, PlantTruth, Measurement);
    type Error = RoleError;
    fn step(&mut self, Actuation(tick): Actuation) -> Result<Self::Outputs, RoleError> {
        self.faults.slow_down(tick.header.step);
        let (measurement, truth) = self.stage.on_tick(&tick)?;
        Ok((tick, truth, measurement))
    }
}

impl Component for EstimatorNode {
    type Inputs = (Measurement,);
    type Outputs = (Estimate,);
    type Error = RoleError;
    fn step(&mut self, (m,): (Measurement,)) -> Result<Self::Outputs, RoleError> {
        self.faults.slow_down(m.header.step);
        Ok((self.stage.on_measurement(&m)?,))
    }
}

/// A controller that becomes active may have started after the references of the steps just
/// ahead went out: the planner publishes them again from the first tick naming it.
impl Lookahead for PlannerNode {
    type Input = Tick;
    type Output = Reference;
    type Error = RoleError;
    fn at_step(&mut self, step: u64) -> Result<Reference, RoleError> {
        self.faults.slow_down(step);
        let reference = self.stage.at_step(step);
        // Before the reference: a cycle's timing is in when the supervisor has its reference.
        for mut timing in self.stage.take_timings() {
            timing.header.sender = self.instance;
            self.timings.publish(&timing)?;
        }
        Ok(reference)
    }
    fn rewinds(&mut self, tick: &Tick) -> bool {
        self.active.replace(tick.active_controller).is_some_and(|a| a != tick.active_controller)
    }
}

/// The built-in law's command; on the first step of an instance that replaces another, its
/// states start from that step's estimate, reference and applied torque, exactly as in the
/// in-process runner's swap.
impl Controller for BuiltIn {
    type Error = StageError;
    fn step(&mut self, input: &Input) -> Result<Output, StageError> {
        let (e, r) = (&input.estimate, &input.reference);
        if input.taking_over {
            self.stage.take_over(e, r, &input.applied_tau_v)?;
        }
        faults::slow_down(&self.injected, FaultRole::Controller, input.step);
        let (step, applied) = (input.step, &input.applied_tau_v);
        let c = faults::controller_step(&mut self.stage, &self.injected, step, e, r, applied)?;
        Ok(Output {
            tau_v: c.tau_v,
            tau: Some(c.tau),
            nominal_tau_v: Some(c.nominal_tau_v),
            barrier: Some(c.barrier),
            flags: c.flags,
        })
    }
}

/// Reads all of stdin (`what` it holds, for the error).
fn read_stdin(what: &str) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::io::stdin().read_to_end(&mut bytes).with_context(|| format!("reading {what}"))?;
    Ok(bytes)
}

/// Reads the catch-up history from stdin.
fn read_history<T: Replayable>() -> Result<Vec<T>> {
    Ok(catch_up::decode(&read_stdin("the catch-up history")?)?)
}

/// The planner's stage: the supervisor's plan from stdin, or planned here.
fn planner_stage(scenario: &Scenario, plan_on_stdin: bool) -> Result<PlannerStage> {
    if !plan_on_stdin {
        return Ok(PlannerStage::new(scenario)?);
    }
    let bytes = read_stdin("the planned reference")?;
    Ok(PlannerStage::with_source(plan_handover::decode(&bytes, scenario)?, scenario)?)
}

/// Runs one component process until the supervisor stops it (or disappears).
pub fn run(args: &NodeArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let run_id = RunId::new(&args.run_id)?;
    let role = match args.role {
        Role::Plant => FaultRole::Plant,
        Role::Estimator => FaultRole::Estimator,
        Role::Planner => FaultRole::Planner,
        Role::Controller => FaultRole::Controller,
    };
    let faults = Faults { role, injected: scenario.faults.clone() };
    if args.catch_up && !matches!(args.role, Role::Plant | Role::Estimator) {
        bail!("--catch-up is for the plant and the estimator only");
    }
    if args.last_is_live && args.role != Role::Estimator {
        bail!("--last-is-live is for the estimator only");
    }
    if args.plan_on_stdin && args.role != Role::Planner {
        bail!("--plan-on-stdin is for the planner only");
    }
    // Everything slow (planning, replaying) happens before the node joins the bus, so that its
    // ready event means "ready for the next step"; it then runs on the lockstep's CPU.
    // Only the run's supervisor (this process's parent) and the processes it started may feed
    // this one (see `bus::trust`).
    // SAFETY: getppid has no preconditions.
    let trust = Trust::new(&run_id, unsafe { libc::getppid() } as u32);
    let open = || {
        Ok::<_, BusError>(
            Bus::open(&run_id, args.role.name(), args.instance)?.trusting(trust.clone()),
        )
    };
    let join = || {
        if let Some(cpu) = args.cpu {
            affinity::join_chain(cpu);
        }
        open()
    };
    let exit = match args.role {
        Role::Plant => {
            let mut stage = PlantKind::new(&scenario)?;
            let check = CommandCheck::new(&scenario);
            let history = if args.catch_up { read_history::<Tick>()? } else { Vec::new() };
            for tick in &history {
                stage.on_tick(tick)?;
            }
            let arbiter = match history.last() {
                Some(last) => Arbiter::new(check, last.header.step + 1, last.active_controller),
                None => Arbiter::fresh(check),
            };
            let bus = join()?;
            let buffers = ActuationBuffers::new(arbiter, trust.clone());
            run_node_with(&bus, &mut PlantNode { stage, faults }, buffers)?
        }
        Role::Estimator => {
            let mut stage = EstimatorStage::new(&scenario)?;
            let mut history = if args.catch_up { read_history()? } else { Vec::new() };
            let live = if args.last_is_live { history.pop() } else { None };
            for m in &history {
                stage.on_measurement(m)?;
            }
            let bus = join()?;
            let mut buffers = <(Measurement,) as Inputs>::Buffers::default();
            if let Some(m) = live {
                buffers.0.push(m, None);
            }
            run_node_with(&bus, &mut EstimatorNode { stage, faults }, buffers)?
        }
        Role::Planner => {
            let stage = planner_stage(&scenario, args.plan_on_stdin)?;
            // Off the lockstep, so not on its core.
            let bus = open()?;
            let (timings, instance) = (bus.publisher()?, args.instance);
            let mut node = PlannerNode { stage, active: None, faults, timings, instance };
            run_ahead(&bus, &mut node, PLANNER_LEAD, PLANNER_POLL)?
        }
        Role::Controller if args.fmu.is_some() => {
            let text = args.fmu.as_deref().unwrap_or_default();
            let config: plant::FmuConfig =
                serde_json::from_str(text).with_context(|| format!("--fmu {text}"))?;
            let mut controller = FmuController::new(&config)?;
            let join = Join {
                run: run_id.clone(),
                instance: args.instance,
                cpu: args.cpu,
                describe: format!("fmu {}", config.path.display()),
                protocol_version: PROTOCOL_VERSION,
                spawned: true,
                remote: None,
            };
            protocol::serve(&mut controller, &join)?
        }
        Role::Controller => {
            let law = match &args.law {
                Some(name) => parse_law(name)?,
                None => scenario.controller.config.law,
            };
            // protocol::serve applies the run's [safety] filter, as to any controller.
            let stage = ControllerStage::unfiltered(&scenario, law, args.instance)?;
            let join = Join {
                run: run_id.clone(),
                instance: args.instance,
                cpu: args.cpu,
                describe: law.name().to_owned(),
                protocol_version: PROTOCOL_VERSION,
                spawned: true,
                remote: None,
            };
            std::thread::sleep(faults::start_delay(&scenario.faults));
            protocol::serve(&mut BuiltIn { stage, injected: faults.injected }, &join)?
        }
    };
    if exit == bus::NodeExit::SupervisorGone {
        eprintln!("{} (instance {}): supervisor gone, exiting", args.role.name(), args.instance);
    }
    Ok(())
}
