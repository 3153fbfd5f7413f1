//! The component processes: `ballbot node <role>` runs one stage of [`sim::stages`] as a bus
//! node (DESIGN.md: one executable serves every role, so `cargo run` needs no other binary).

use anyhow::{Context, Result};
use bus::samples::{Command, Estimate, Measurement, PlantTruth, Reference, Tick};
use bus::{Bus, Component, RunId, run_node};
use controller::Law;
use sim::Scenario;
use sim::stages::{ControllerStage, EstimatorStage, PlannerStage, PlantStage, StageError};
use std::path::PathBuf;
use std::time::Duration;

/// The four component roles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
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
    /// Test only: sleep this long in every step from `--slow-from-step` on [ms].
    #[arg(long, default_value_t = 0.0, hide = true)]
    pub slow_ms: f64,
    /// Test only: first step that is slowed down.
    #[arg(long, default_value_t = 0, hide = true)]
    pub slow_from_step: u64,
}

/// Parses a law name as written in scenario files (`hsmc-eso`, `pd-eso`, `lqr-3d`).
pub fn parse_law(name: &str) -> Result<Law> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
        .with_context(|| format!("unknown controller law `{name}` (hsmc-eso, pd-eso, lqr-3d)"))
}

/// Test-only artificial slowness of a stage.
#[derive(Clone, Copy, Debug)]
struct Slowdown {
    delay: Duration,
    from_step: u64,
}

impl Slowdown {
    fn apply(&self, step: u64) {
        if step >= self.from_step && !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
    }
}

struct PlantNode(PlantStage, Slowdown);
struct EstimatorNode(EstimatorStage, Slowdown);
struct PlannerNode(PlannerStage, Slowdown);
struct ControllerNode {
    stage: ControllerStage,
    slow: Slowdown,
    started: bool,
}

impl Component for PlantNode {
    type Inputs = (Tick,);
    type Outputs = (Measurement, PlantTruth);
    type Error = StageError;
    fn step(&mut self, (tick,): (Tick,)) -> Result<Self::Outputs, StageError> {
        self.1.apply(tick.header.step);
        self.0.on_tick(&tick)
    }
}

impl Component for EstimatorNode {
    type Inputs = (Measurement,);
    type Outputs = (Estimate,);
    type Error = StageError;
    fn step(&mut self, (m,): (Measurement,)) -> Result<Self::Outputs, StageError> {
        self.1.apply(m.header.step);
        Ok((self.0.on_measurement(&m)?,))
    }
}

impl Component for PlannerNode {
    type Inputs = (Tick,);
    type Outputs = (Reference,);
    type Error = StageError;
    fn step(&mut self, (tick,): (Tick,)) -> Result<Self::Outputs, StageError> {
        self.1.apply(tick.header.step);
        Ok((self.0.on_tick(&tick),))
    }
}

impl Component for ControllerNode {
    type Inputs = (Estimate, Reference, Tick);
    type Outputs = (Command,);
    type Error = StageError;
    fn step(
        &mut self,
        (e, r, tick): (Estimate, Reference, Tick),
    ) -> Result<Self::Outputs, StageError> {
        self.slow.apply(e.header.step);
        if !self.started {
            // A controller that joins mid-run (hot swap) starts its states from the estimate.
            if e.header.step > 0 {
                self.stage.take_over(&e, &r, &tick.tau_v)?;
            }
            self.started = true;
        }
        Ok((self.stage.on_inputs(&e, &r)?,))
    }
}

/// Runs one component process until the supervisor stops it (or disappears).
pub fn run(args: &NodeArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let run_id = RunId::new(&args.run_id)?;
    let bus = Bus::open(&run_id, args.role.name(), args.instance)?;
    let slow = Slowdown {
        delay: Duration::from_secs_f64(args.slow_ms / 1e3),
        from_step: args.slow_from_step,
    };
    let exit = match args.role {
        Role::Plant => run_node(&bus, &mut PlantNode(PlantStage::new(&scenario)?, slow))?,
        Role::Estimator => {
            run_node(&bus, &mut EstimatorNode(EstimatorStage::new(&scenario)?, slow))?
        }
        Role::Planner => run_node(&bus, &mut PlannerNode(PlannerStage::new(&scenario)?, slow))?,
        Role::Controller => {
            let law = match &args.law {
                Some(name) => parse_law(name)?,
                None => scenario.controller.law,
            };
            let stage = ControllerStage::new(&scenario, law, args.instance)?;
            run_node(&bus, &mut ControllerNode { stage, slow, started: false })?
        }
    };
    tracing_exit(args.role, exit);
    Ok(())
}

fn tracing_exit(role: Role, exit: bus::NodeExit) {
    if exit == bus::NodeExit::SupervisorGone {
        eprintln!("{}: supervisor gone, exiting", role.name());
    }
}
