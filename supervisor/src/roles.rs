//! The component processes: `ballbot node <role>` runs one stage of [`sim::stages`] as a bus
//! node (DESIGN.md: one executable serves every role, so `cargo run` needs no other binary).
//!
//! # One wake-up per process and step
//!
//! Each process sleeps on exactly one input, the one that completes its step, and takes any
//! other input it needs from a subscriber it does not sleep on (a *side input*):
//!
//! ```text
//! supervisor -Tick k-> plant -Truth, Measurement k-> estimator -Estimate k-> controller -Command k-> supervisor
//!                      planner (polls the ticks) -References ahead--------------^ (side inputs: Reference k, Tick k)
//! ```
//!
//! Four hops in sequence per step, on the lockstep's core (`crate::affinity`). The reference
//! of a step depends on nothing but the step, so the planner runs ahead of the lockstep, on
//! another core, without being woken by the ticks ([`bus::run_ahead`]): every
//! [`PLANNER_POLL`] it takes the ticks that came and publishes every reference up to step
//! `newest tick + PLANNER_LEAD` not published yet (again from the step at which a controller
//! takes over, since that one may have started after they went out). Four wake-ups per step
//! instead of five: scenario 1 went from 42.5 to 38.5 us per step (see
//! `supervisor/benches/lockstep.rs`). Tick `k` is always in before estimate `k` (the plant got
//! it first); reference `k` almost always is, and when it is not (at the first step, after a
//! swap, or with the lockstep faster than the planner's lead) the controller waits for it, up
//! to the step deadline (after which the step is the supervisor's).
//!
//! # Controllers and the active instance
//!
//! Several controller processes may be alive during a hot swap. Each one reads tick `k`'s
//! `active_controller`: only the active instance computes; the others publish an idle command
//! (flag [`IDLE_FLAG`]) that the supervisor ignores. A controller that is not the run's first
//! (`instance::CONTROLLER`) takes over at its first active step: its states start from that
//! step's estimate, reference and applied torque, exactly as the in-process runner's swap does.

use crate::affinity;
use crate::catch_up::{self, Replayable};
use anyhow::{Context, Result, bail};
use bus::samples::{Command, Estimate, Measurement, PlantTruth, Reference, Tick};
use bus::step_buffer::StepBuffer;
use bus::{
    Bus, BusError, Component, Lookahead, RunId, Sample, Subscriber, Wake, run_ahead, run_node,
    with_waiter,
};
use controller::Law;
use sim::Scenario;
use sim::stages::{
    ControllerStage, EstimatorStage, PlannerStage, PlantStage, StageError, instance,
};
use std::io::Read;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// [`Command::flags`] bit of an idle command: the sender is not the active controller of the
/// step and computed nothing.
pub const IDLE_FLAG: u64 = 1 << 63;

/// Steps the planner publishes ahead of the newest tick (see the module documentation).
pub const PLANNER_LEAD: u64 = 32;

/// How often the planner looks for new ticks: [`PLANNER_LEAD`] steps must take longer, else
/// the controller waits for references (correct, only slower).
pub const PLANNER_POLL: Duration = Duration::from_micros(250);

/// The four component roles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Role {
    /// The plant: integrates the 3D model.
    Plant,
    /// The estimator: ESO per plane and the yaw Kalman filter.
    Estimator,
    /// The planner: plans at start-up, then publishes the reference of each step.
    Planner,
    /// A controller instance.
    Controller,
}

impl Role {
    /// The bus role name of the process.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Estimator => "estimator",
            Role::Planner => "planner",
            Role::Controller => "controller",
        }
    }

    /// Parses a bus role name.
    pub fn from_name(name: &str) -> Option<Role> {
        [Role::Plant, Role::Estimator, Role::Planner, Role::Controller]
            .into_iter()
            .find(|r| r.name() == name)
    }
}

/// Arguments of `ballbot node` (started by the supervisor, not by users).
#[derive(Debug, Clone, clap::Args)]
pub struct NodeArgs {
    /// The role of this process.
    pub role: Role,
    /// The scenario file of the run.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run's id (namespaces its services).
    #[arg(long)]
    pub run_id: String,
    /// This process's instance id.
    #[arg(long)]
    pub instance: u64,
    /// Controller law (controller role only; the scenario's when absent).
    #[arg(long)]
    pub law: Option<String>,
    /// Replay the catch-up history on stdin before joining (plant: ticks, estimator:
    /// measurements of every earlier step; see `catch_up`).
    #[arg(long, hide = true)]
    pub catch_up: bool,
    /// Pin the process to this CPU once it joins the lockstep (see `crate::affinity`).
    #[arg(long, hide = true)]
    pub cpu: Option<usize>,
    /// Test only: sleep this long in every step from `--slow-from-step` on, in milliseconds.
    #[arg(long, default_value_t = 0.0, hide = true)]
    pub slow_ms: f64,
    /// Test only: first step that is slowed down.
    #[arg(long, default_value_t = 0, hide = true)]
    pub slow_from_step: u64,
    /// Test only (controller): sleep this long after joining the bus, before the node's ports
    /// are created, in milliseconds (a slow start-up, during which the lockstep runs on).
    #[arg(long, default_value_t = 0.0, hide = true)]
    pub slow_join_ms: f64,
    /// Test only (controller): command NaN torques at this step (repeatable).
    #[arg(long, hide = true)]
    pub nan_at_step: Vec<u64>,
}

/// Parses a law name as written in scenario files (`hsmc-eso`, `pd-eso`, `lqr-3d`).
pub fn parse_law(name: &str) -> Result<Law> {
    Law::from_name(name)
        .with_context(|| format!("unknown controller law `{name}` (hsmc-eso, pd-eso, lqr-3d)"))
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

/// Test-only artificial faults of a stage.
#[derive(Clone, Debug, Default)]
struct TestFaults {
    delay: Duration,
    slow_from: u64,
    nan_at: Vec<u64>,
}

impl TestFaults {
    fn slow_down(&self, step: u64) {
        if step >= self.slow_from && !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
    }
}

/// An input the node does not sleep on, read when the waking input of a step arrives. It is
/// subscribed to when the node joins ([`Component::join`]); before, it has nothing.
struct SideInput<T: Sample> {
    subscriber: Option<Subscriber<T>>,
    held: StepBuffer<T>,
}

impl<T: Sample> SideInput<T> {
    fn unsubscribed() -> Self {
        Self { subscriber: None, held: StepBuffer::default() }
    }

    fn subscribe(&mut self, bus: &Bus) -> Result<(), BusError> {
        self.subscriber = Some(bus.subscriber()?);
        Ok(())
    }

    /// The sample of `step`, if it has arrived (older ones are dropped, later ones kept).
    fn take(&mut self, step: u64) -> Result<Option<T>, BusError> {
        let held = &mut self.held;
        if let Some(subscriber) = &self.subscriber {
            subscriber.drain(|s| held.push(s, Some(step)))?;
        }
        Ok(held.take(step))
    }

    /// The sample of `step`, waiting (asleep) up to `timeout` for it.
    fn wait_for(&mut self, step: u64, timeout: Duration) -> Result<Option<T>, BusError> {
        if let Some(sample) = self.take(step)? {
            return Ok(Some(sample));
        }
        let Some(subscriber) = &self.subscriber else { return Ok(None) };
        let end = Instant::now() + timeout;
        with_waiter(&[subscriber], |w| {
            loop {
                let held = &mut self.held;
                subscriber.drain(|s| held.push(s, Some(step)))?;
                if let Some(sample) = held.take(step) {
                    return Ok(Some(sample));
                }
                let left = end.saturating_duration_since(Instant::now());
                if left.is_zero() || w.wait(left)? == Wake::Terminate {
                    return Ok(None);
                }
            }
        })?
    }
}

struct PlantNode(PlantStage, TestFaults);
struct EstimatorNode(EstimatorStage, TestFaults);
struct PlannerNode {
    stage: PlannerStage,
    /// The active controller of the newest tick.
    active: Option<u64>,
    faults: TestFaults,
}

struct ControllerNode {
    stage: ControllerStage,
    references: SideInput<Reference>,
    ticks: SideInput<Tick>,
    /// Longest wait for a late reference (the step deadline).
    patience: Duration,
    takes_over: bool,
    started: bool,
    faults: TestFaults,
}

/// The truth goes out before the measurement: the supervisor sleeps only on the command, so
/// every sample of the step it drains must be published before the chain moves on (a plant
/// preempted between its two publishes would otherwise leave the truth behind the command).
impl Component for PlantNode {
    type Inputs = (Tick,);
    type Outputs = (PlantTruth, Measurement);
    type Error = RoleError;
    fn step(&mut self, (tick,): (Tick,)) -> Result<Self::Outputs, RoleError> {
        self.1.slow_down(tick.header.step);
        let (measurement, truth) = self.0.on_tick(&tick)?;
        Ok((truth, measurement))
    }
}

impl Component for EstimatorNode {
    type Inputs = (Measurement,);
    type Outputs = (Estimate,);
    type Error = RoleError;
    fn step(&mut self, (m,): (Measurement,)) -> Result<Self::Outputs, RoleError> {
        self.1.slow_down(m.header.step);
        Ok((self.0.on_measurement(&m)?,))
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
        Ok(self.stage.at_step(step))
    }
    fn rewinds(&mut self, tick: &Tick) -> bool {
        self.active.replace(tick.active_controller).is_some_and(|a| a != tick.active_controller)
    }
}

/// The command of an instance that is not active for the step.
fn idle() -> Command {
    Command { flags: IDLE_FLAG, ..Command::default() }
}

impl Component for ControllerNode {
    type Inputs = (Estimate,);
    type Outputs = (Command,);
    type Error = RoleError;
    /// The ticks and references are subscribed to only now. Subscribed at start-up, a
    /// controller started for a swap could let a full buffer of ticks (64, 32 ms at 2x real
    /// time) pile up while it created its other ports; the tick of its first active step was
    /// then discarded and that step missed its deadline (seen once in CI, in
    /// `supervisor/tests/hot_swap.rs`).
    fn join(&mut self, bus: &Bus) -> Result<(), BusError> {
        self.ticks.subscribe(bus)?;
        self.references.subscribe(bus)
    }
    fn step(&mut self, (e,): (Estimate,)) -> Result<Self::Outputs, RoleError> {
        let k = e.header.step;
        // No tick of this step: it joined during the step and cannot be its active instance.
        let Some(tick) = self.ticks.take(k)? else {
            return Ok((idle(),));
        };
        if tick.active_controller != self.stage.instance() {
            // Not waiting for it, but keeping the references' buffer short.
            self.references.take(k)?;
            return Ok((idle(),));
        }
        let Some(r) = self.references.wait_for(k, self.patience)? else {
            return Ok((idle(),));
        };
        self.faults.slow_down(k);
        if !self.started {
            if self.takes_over {
                self.stage.take_over(&e, &r, &tick.tau_v)?;
            }
            self.started = true;
        }
        let mut command = self.stage.on_inputs(&e, &r)?;
        if self.faults.nan_at.contains(&k) {
            command.tau_v = [f64::NAN; 3];
            command.tau = [f64::NAN; 3];
        }
        Ok((command,))
    }
}

/// Reads the catch-up history from stdin.
fn read_history<T: Replayable>() -> Result<Vec<T>> {
    let mut bytes = Vec::new();
    std::io::stdin().read_to_end(&mut bytes).context("reading the catch-up history")?;
    Ok(catch_up::decode(&bytes)?)
}

/// Runs one component process until the supervisor stops it (or disappears).
pub fn run(args: &NodeArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let run_id = RunId::new(&args.run_id)?;
    let faults = TestFaults {
        delay: Duration::from_secs_f64(args.slow_ms.max(0.0) / 1e3),
        slow_from: args.slow_from_step,
        nan_at: args.nan_at_step.clone(),
    };
    if args.catch_up && !matches!(args.role, Role::Plant | Role::Estimator) {
        bail!("--catch-up is for the plant and the estimator only");
    }
    // Everything slow (planning, replaying) happens before the node joins the bus, so that its
    // ready event means "ready for the next step"; it then runs on the lockstep's CPU.
    let join = |role: Role| {
        if let Some(cpu) = args.cpu {
            affinity::pin_current_thread(cpu);
        }
        Bus::open(&run_id, role.name(), args.instance)
    };
    let exit = match args.role {
        Role::Plant => {
            let mut stage = PlantStage::new(&scenario)?;
            if args.catch_up {
                for tick in read_history::<Tick>()? {
                    stage.on_tick(&tick)?;
                }
            }
            let bus = join(args.role)?;
            run_node(&bus, &mut PlantNode(stage, faults))?
        }
        Role::Estimator => {
            let mut stage = EstimatorStage::new(&scenario)?;
            if args.catch_up {
                for m in read_history::<Measurement>()? {
                    stage.on_measurement(&m)?;
                }
            }
            let bus = join(args.role)?;
            run_node(&bus, &mut EstimatorNode(stage, faults))?
        }
        Role::Planner => {
            let stage = PlannerStage::new(&scenario)?;
            // Off the lockstep, so not on its core.
            let bus = Bus::open(&run_id, args.role.name(), args.instance)?;
            let mut node = PlannerNode { stage, active: None, faults };
            run_ahead(&bus, &mut node, PLANNER_LEAD, PLANNER_POLL)?
        }
        Role::Controller => {
            let law = match &args.law {
                Some(name) => parse_law(name)?,
                None => scenario.controller.law,
            };
            let stage = ControllerStage::new(&scenario, law, args.instance)?;
            let bus = join(args.role)?;
            let mut node = ControllerNode {
                stage,
                references: SideInput::unsubscribed(),
                ticks: SideInput::unsubscribed(),
                patience: Duration::from_secs_f64(scenario.timing.step_deadline_ms / 1e3),
                takes_over: args.instance != instance::CONTROLLER,
                started: false,
                faults,
            };
            std::thread::sleep(Duration::from_secs_f64(args.slow_join_ms.max(0.0) / 1e3));
            run_node(&bus, &mut node)?
        }
    };
    if exit == bus::NodeExit::SupervisorGone {
        eprintln!("{} (instance {}): supervisor gone, exiting", args.role.name(), args.instance);
    }
    Ok(())
}
