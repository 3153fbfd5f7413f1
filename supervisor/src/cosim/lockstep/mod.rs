//! The supervisor's lockstep loop (see [`super`]): its state, the run, and one step, from the
//! collection of the step's samples to the gate's decision and the next step's go-ahead. The
//! loop's other jobs are modules of their own, each an `impl` of [`Supervisor`]:
//!
//! - [`pacing`]: the go-aheads that let the plant run ahead, and the wall clock under
//!   `--realtime`;
//! - [`boundary`]: the step boundary, where scripted swaps' processes start ahead of time, the
//!   processes a step needs are waited for, and the active controller switches;
//! - [`collect`]: taking a step's samples from the bus until they are in or the deadline passes;
//! - [`requests`]: the components' events, controllers' join requests and control requests
//!   (`ballbot swap`, `ballbot ps`);
//! - [`recovery`]: hung and exited processes, failed swaps, and restarts with their histories.

mod boundary;
mod collect;
mod pacing;
mod recovery;
mod requests;

use super::controllers::Controllers;
use super::fault_echo::FaultEcho;
use super::procs::{Exit, Procs};
use super::slots::{Early, PerRole, StepSlots};
use super::standby::Standby;
use super::{CoSimOptions, EXIT_CHECK_STEPS};
use crate::role::Role;
use anyhow::{Result, anyhow, bail};
use bus::samples::{
    Admission, Command, ControlRequest, Estimate, Event, EventKind, Go, Header, JoinRequest,
    Measurement, PlannerTiming, PlantTruth, Reference, StepTiming, Stop, Tick,
};
use bus::{Bus, Publisher, Subscriber, Trust, Waiter, Wakeable};
use sim::InstanceId;
use sim::Scenario;
use sim::decision;
use sim::gate::{Approved, Gate, Refusal};
use sim::lockstep::{GOAL_TOLERANCE, SampleSink, event, swap_schedule};
use sim::metrics::{MetricsAccumulator, Summary};
use sim::scenario::ControllerSpec;
use sim::stages::PlannerStage;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The supervisor's ports on the run's services.
pub struct Ports {
    gos: Publisher<Go>,
    stops: Publisher<Stop>,
    timings: Publisher<StepTiming>,
    events_out: Publisher<Event>,
    ticks: Subscriber<Tick>,
    measurements: Subscriber<Measurement>,
    truths: Subscriber<PlantTruth>,
    estimates: Subscriber<Estimate>,
    references: Subscriber<Reference>,
    planner_timings: Subscriber<PlannerTiming>,
    /// Commands: the supervisor sleeps on these under `--realtime` (each step waits for its
    /// decision there; otherwise it looks at them every [`POLL`](super::POLL)) ...
    pub commands: Subscriber<Command>,
    /// ... always on events (components announcing themselves) ...
    pub events: Subscriber<Event>,
    /// ... on control requests (`ballbot swap`, `ballbot ps`) ...
    pub control: Subscriber<ControlRequest>,
    /// ... and on controllers asking to join.
    pub joins: Subscriber<JoinRequest>,
    admissions: Publisher<Admission>,
}

impl Ports {
    /// The subscribers whose publishers the run's trust restricts.
    fn guarded(&self) -> [&dyn Wakeable; 8] {
        let p = self;
        [
            &p.ticks,
            &p.measurements,
            &p.truths,
            &p.estimates,
            &p.references,
            &p.planner_timings,
            &p.commands,
            &p.events,
        ]
    }

    /// Opens every port (before any component starts: there is no history).
    pub fn open(bus: &Bus) -> Result<Self> {
        Ok(Self {
            gos: bus.publisher()?,
            stops: bus.publisher()?,
            timings: bus.publisher()?,
            events_out: bus.publisher()?,
            ticks: bus.subscriber()?,
            measurements: bus.subscriber()?,
            truths: bus.subscriber()?,
            estimates: bus.subscriber()?,
            references: bus.subscriber()?,
            planner_timings: bus.subscriber()?,
            commands: bus.subscriber()?,
            events: bus.subscriber()?,
            control: bus.subscriber()?,
            joins: bus.subscriber()?,
            admissions: bus.publisher()?,
        })
    }
}

/// The instance id of a role that has exactly one process.
fn fixed_instance(role: Role) -> InstanceId {
    match role {
        Role::Plant => InstanceId::PLANT,
        Role::Estimator => InstanceId::ESTIMATOR,
        Role::Planner => InstanceId::PLANNER,
        Role::Controller => InstanceId::FIRST_CONTROLLER,
    }
}

/// A process that ended, as the supervisor saw it.
struct Ended {
    exit: Exit,
    /// Killed by the supervisor because it hung.
    hung: bool,
    noticed: Instant,
    /// The step it ended at: the one being collected when it was noticed, or the later step
    /// whose failure it reported (the chain runs ahead of the supervisor); handled then.
    step: u64,
}

/// The state of a multi-process run.
pub struct Supervisor<'a, S: SampleSink> {
    options: &'a CoSimOptions,
    ports: &'a Ports,
    procs: Procs,
    sink: &'a mut S,
    standby: Standby,
    controllers: Controllers,
    /// What every admission carries (period, limits, `Omega`, deadline).
    admission: Admission,
    /// Who may publish on the run's topics; attached controllers are admitted to it.
    trust: Arc<Trust>,
    gate: Gate,
    metrics: MetricsAccumulator,
    summary: Summary,
    approved: Approved,
    period: f64,
    steps: u64,
    step_deadline: Duration,
    startup_deadline: Duration,
    /// Samples of steps not collected yet (the planner publishes ahead, see `ballbot node` in
    /// the `cli` crate; the plant runs up to [`GO_AHEAD`](super::GO_AHEAD) steps ahead).
    early: Early,
    /// Events of the nodes about steps not collected yet, logged when their step is.
    early_events: Vec<Event>,
    /// The planner's replanning timings of steps not collected yet, likewise.
    early_planner_timings: Vec<PlannerTiming>,
    /// The first replanning cycle whose timing is not logged yet (a restarted planner runs
    /// the earlier ones again).
    next_planner_cycle: u64,
    /// The run replans (`[planner] replan`): only then does the planner publish timings.
    replans: bool,
    /// The newest step whose [`Go`] is out since the last decided one.
    go_out: Option<u64>,
    /// Whether the command of the step being collected passed the gate (the plant then runs
    /// the next step on it, if that step's `Go` is out).
    command_taken: bool,
    /// The first step of the newest restarted plant (its first `Go` must be decided).
    plant_resumes: u64,
    /// Ended processes not handled yet.
    ended: Vec<Ended>,
    /// Instances that reported a failed step (ended by [`Self::drain_events`], restarted with
    /// that cause).
    /// (the component's own report of it, by instance).
    failed_steps: BTreeMap<InstanceId, String>,
    /// Component faults told on the terminal.
    echo: FaultEcho,
    /// Consecutive completely silent missed deadlines, per role.
    silent: PerRole<u32>,
    /// The lockstep has started (a process that ends before is a start-up error).
    running: bool,
    /// A restarted active controller that was not ready within the start-up deadline mid-run
    /// (a remote that does not rejoin its proxy): until it joins, the steps go on under the
    /// timing policy without waiting for it, and its silence is not taken for a hang.
    unawaited: Option<InstanceId>,
    /// The step being collected and decided.
    current: u64,
    run_start: Instant,
    pacing_origin: Instant,
    paused: Duration,
    step_start: Instant,
}

impl<'a, S: SampleSink> Supervisor<'a, S> {
    /// Starts the four component processes of `scenario`.
    pub fn spawn_initial(procs: &mut Procs, scenario: &Scenario) -> Result<()> {
        for role in [Role::Plant, Role::Estimator, Role::Planner] {
            procs.spawn(role, fixed_instance(role), &[], None)?;
        }
        spawn_controller(procs, InstanceId::FIRST_CONTROLLER, &scenario.controller.first())
    }

    /// The supervisor of a run whose processes `procs` were just started.
    pub fn new(
        scenario: &'a Scenario,
        options: &'a CoSimOptions,
        ports: &'a Ports,
        procs: Procs,
        planner: PlannerStage,
        sink: &'a mut S,
        trust: Arc<Trust>,
    ) -> Result<Self> {
        let period = scenario.control_period_s;
        let steps = scenario.steps();
        let goal = planner.source().goal();
        let now = Instant::now();
        Ok(Self {
            options,
            ports,
            procs,
            sink,
            standby: Standby::new(scenario, planner).map_err(|e| anyhow!("{e}"))?,
            controllers: Controllers::new(
                scenario.controller.first(),
                swap_schedule(&scenario.events, period, steps),
            ),
            admission: admission_of(scenario),
            trust,
            gate: Gate::new(scenario).map_err(|e| anyhow!("{e}"))?,
            metrics: MetricsAccumulator::of_scenario(scenario, goal, GOAL_TOLERANCE),
            summary: Summary {
                scenario: scenario.name.clone(),
                controller: scenario.controller.first().describe(),
                ..Summary::default()
            },
            approved: Approved { tau_v: [0.0; 3], source: InstanceId::SUPERVISOR, refusal: None },
            period,
            steps,
            step_deadline: sim::scenario::ms_duration(scenario.timing.step_deadline_ms)?,
            startup_deadline: sim::scenario::ms_duration(scenario.timing.startup_deadline_ms)?,
            early: Early::default(),
            early_events: Vec::new(),
            early_planner_timings: Vec::new(),
            next_planner_cycle: 0,
            replans: scenario.planner.as_ref().is_some_and(|p| p.replan),
            go_out: None,
            command_taken: false,
            plant_resumes: 0,
            ended: Vec::new(),
            failed_steps: BTreeMap::new(),
            echo: FaultEcho::default(),
            silent: PerRole::default(),
            running: false,
            unawaited: None,
            current: 0,
            run_start: now,
            pacing_origin: now,
            paused: Duration::ZERO,
            step_start: now,
        })
    }

    /// Waits for every process, runs every step, and returns the summary. Never inlined, so
    /// that profilers (`scripts/callgrind_breakdown.sh`) find the supervisor's lockstep loop.
    #[inline(never)]
    pub fn run(&mut self, w: &mut Waiter<'_>) -> Result<Summary> {
        self.await_ready(w, 0)?;
        eprintln!("all components ready; running {} steps", self.steps);
        self.running = true;
        self.run_start = Instant::now();
        self.pacing_origin = self.run_start;
        self.boundary(w, 0)?;
        self.publish_go(0, Some(self.approved))?;
        for k in 0..=self.steps {
            self.step(w, k)?;
        }
        let foreign = self.foreign_samples();
        if foreign > 0 {
            let text = format!("refused {foreign} samples of foreign publishers in all");
            self.emit(self.steps, EventKind::Foreign, InstanceId::NONE, &text)?;
        }
        Ok(self.summary())
    }

    /// When the first step began, once it has.
    pub fn first_step(&self) -> Option<Instant> {
        self.running.then_some(self.run_start)
    }

    /// The summary of the steps run so far (every step once [`Self::run`] has returned it).
    pub fn summary(&mut self) -> Summary {
        let s = &mut self.summary;
        s.wall_time_s = self.run_start.elapsed().as_secs_f64();
        s.sim_time_s = s.steps as f64 * self.period;
        s.real_time_factor = s.sim_time_s / s.wall_time_s.max(1e-9);
        s.max_tilt_rad = self.metrics.max_tilt();
        s.time_to_goal_s = self.metrics.time_to_goal();
        s.reached_goal_s = self.metrics.reached_goal();
        s.peak_torque_nm = self.metrics.peak_torque();
        s.rms_torque_nm = self.metrics.rms_torque();
        s.min_clearance_m = self.metrics.min_clearance();
        s.metrics = self.metrics.criteria();
        self.summary.clone()
    }

    /// Tells on stderr how many faults of each instance were not shown as they happened.
    pub fn tell_fault_counts(&self) {
        self.echo.tell_counts();
    }

    /// Tells every process to stop and waits up to 2 s for them (then kills the rest).
    pub fn stop_all(&mut self) {
        let header = self.header(self.steps);
        let _ = self.ports.stops.publish(&Stop { header, target: Stop::ALL });
        self.procs.join(Duration::from_secs(2));
    }

    fn header(&self, k: u64) -> Header {
        Header { step: k, sim_time: k as f64 * self.period, sender: InstanceId::SUPERVISOR }
    }

    /// Logs an event of the supervisor and publishes it on the bus (for `ballbot swap` and
    /// other observers).
    fn emit(&mut self, k: u64, kind: EventKind, subject: InstanceId, text: &str) -> Result<()> {
        match kind {
            EventKind::ComponentFault => self.echo.echo(subject, text),
            // A NaN or over-limit command, a refused join: named on the terminal as well.
            EventKind::CommandRefused if text.starts_with("refused") => {
                self.echo.echo(subject, &format!("step {k}: {text}"))
            }
            EventKind::CommandRefused => {
                let told = format!("step {k}: refused a command of instance {subject}: {text}");
                self.echo.echo(subject, &told)
            }
            _ => {}
        }
        let e = event(k, self.period, kind, subject, text);
        self.sink.record(&e);
        self.ports.events_out.publish(&e)?;
        Ok(())
    }

    /// One lockstep step.
    fn step(&mut self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
        (self.current, self.command_taken) = (k, false);
        self.step_start = Instant::now();
        for e in self.early_events.extract_if(.., |e| e.header.step <= k) {
            self.sink.record(&e);
        }
        self.go_ahead()?;
        let mut slots = StepSlots::new(k);
        let mut missed = self.collect_plant(w, &mut slots)?;
        let (Some(tick), Some(measurement), Some(truth)) =
            (slots.tick, slots.measurement, slots.truth)
        else {
            bail!("step {k}: no plant output");
        };
        self.check_applied(&tick)?;
        self.standby.push_tick(tick);
        self.standby.push_measurement(measurement);
        self.sink.record(&tick);
        self.sink.record(&measurement);
        self.sink.record(&truth);
        let estimate = match slots.estimate {
            Some(e) => e,
            None => self.standby.estimate(k).map_err(|e| anyhow!("standby estimator: {e}"))?,
        };
        let reference = slots.reference.unwrap_or_else(|| self.standby.reference(k));
        self.record_planner_timings(k)?;
        self.sink.record(&estimate);
        self.sink.record(&reference);
        self.metrics.add(&truth, &reference);
        let timing = StepTiming {
            header: self.header(k),
            stage_ns: slots.arrival_ns,
            step_ns: self.step_start.elapsed().as_nanos() as u64,
        };
        self.ports.timings.publish(&timing)?;
        self.sink.record(&timing);
        if k == self.steps {
            return Ok(());
        }
        if let Some(c) = &slots.command {
            self.sink.record(c);
        }
        if let Some(culprit) = slots.culprit() {
            missed = true;
            let subject = self.instance_of(culprit);
            let text = decision::deadline_miss(k, &missing(&slots), culprit.name());
            self.emit(k, EventKind::DeadlineMiss, subject, &text)?;
            let waited = self.step_start.elapsed().as_secs_f64() * 1e3;
            let text = format!("step {k}: waited {waited:.1} ms for the {}", culprit.name());
            self.emit(k, EventKind::Info, subject, &text)?;
        }
        if missed {
            self.summary.deadline_misses += 1;
        }
        self.decide(k, slots.command.as_ref(), &estimate, &reference)?;
        self.command_taken = self.approved.refusal.is_none();
        // A requested swap's new controller commanded its first step: the swap holds.
        if self.command_taken
            && let Some(trial) = self.controllers.confirm()
        {
            let text = format!("took over: controller {} commands", self.controllers.active());
            self.emit(k, EventKind::Info, trial.by, &text)?;
        }
        self.check_hung(&slots);
        if k % EXIT_CHECK_STEPS == 0 {
            self.poll_exits();
        }
        self.handle_ended()?;
        // The plant runs step k + 1 on its own only on an approved command and a go-ahead;
        // a process that is starting again is waited for.
        if !self.command_taken
            || self.go_out.is_none_or(|out| out <= k)
            || self.unready(k + 1).next().is_some()
        {
            self.boundary(w, k + 1)?;
            self.pace(w, k + 1)?;
            self.publish_go(k + 1, Some(self.approved))?;
        } else {
            // The boundary's work that does not switch the active controller.
            self.start_scheduled(k + 1)?;
            self.expire_requests(k + 1)?;
        }
        for old in self.controllers.take_retiring() {
            if self.procs.is_running(old) {
                self.ports.stops.publish(&Stop { header: self.header(k), target: old })?;
            }
        }
        self.summary.steps = k + 1;
        Ok(())
    }

    /// Logs the planner's replanning timings of the steps up to `k` (the planner runs ahead,
    /// so those of later cycles wait for their step); nothing to look at in a run that does
    /// not replan.
    fn record_planner_timings(&mut self, k: u64) -> Result<()> {
        if !self.replans {
            return Ok(());
        }
        let (early, next) = (&mut self.early_planner_timings, &mut self.next_planner_cycle);
        self.ports.planner_timings.drain(|t| early.push(t))?;
        for timing in early.extract_if(.., |t| t.header.step <= k) {
            if timing.cycle >= *next {
                *next = timing.cycle + 1;
                self.sink.record(&timing);
            }
        }
        Ok(())
    }

    /// Compares the tick of the step with the actuation the supervisor decided: they differ
    /// only when a command arrived as its deadline passed and reached the plant before the
    /// decided [`Go`] (the plant applies whichever comes first). The plant's tick is what
    /// happened: it is logged, and a held command is the one applied.
    fn check_applied(&mut self, tick: &Tick) -> Result<()> {
        let k = tick.header.step;
        if k == 0 || (tick.tau_v, tick.source) == (self.approved.tau_v, self.approved.source) {
            return Ok(());
        }
        self.gate.applied(tick.tau_v);
        self.approved.tau_v = tick.tau_v;
        self.approved.source = tick.source;
        let text = format!(
            "step {}: the plant applied the command of controller {} that arrived as the \
             deadline passed",
            k - 1,
            tick.source
        );
        self.emit(k, EventKind::Info, tick.source, &text)
    }

    /// The instance currently serving `role`.
    fn instance_of(&self, role: Role) -> InstanceId {
        match role {
            Role::Controller => self.controllers.active(),
            r => fixed_instance(r),
        }
    }

    /// Decides the actuation of step `k` with the gate ([`decision::decide`]) and logs its
    /// events.
    fn decide(
        &mut self,
        k: u64,
        command: Option<&Command>,
        estimate: &Estimate,
        reference: &Reference,
    ) -> Result<()> {
        let active = self.controllers.active();
        let decided = match decision::decide(&mut self.gate, active, command, estimate, reference) {
            Ok(decided) => decided,
            Err((refusal, reason)) => {
                if refusal != Refusal::Missing {
                    self.emit(k, refusal.event_kind(), active, &reason)?;
                }
                bail!("step {k}: aborted by the miss policy: {reason}");
            }
        };
        for note in &decided.notes {
            self.emit(k, note.kind, note.subject, &note.text)?;
        }
        self.summary.faults += u64::from(decided.is_fault());
        self.approved = decided.approved;
        Ok(())
    }
}

/// The samples after the plant's that step `slots` lacks, in the chain's order, as a deadline
/// miss names them.
fn missing(slots: &StepSlots) -> Vec<&'static str> {
    [
        ("estimate", slots.estimate.is_none()),
        ("reference", slots.reference.is_none()),
        ("command", slots.command.is_none()),
    ]
    .into_iter()
    .filter_map(|(name, gone)| gone.then_some(name))
    .collect()
}

/// Starts controller `id` as `spec` says: `ballbot node controller --law ...`, the external
/// program or `ballbot node controller --fmu <its settings as JSON>`.
fn spawn_controller(procs: &mut Procs, id: InstanceId, spec: &ControllerSpec) -> Result<()> {
    match spec {
        ControllerSpec::Law(law) => procs.spawn(Role::Controller, id, &["--law", law.name()], None),
        ControllerSpec::Exec(exec) => procs.spawn_exec(id, exec),
        ControllerSpec::Fmu(fmu) => {
            let config = serde_json::to_string(fmu)?;
            procs.spawn(Role::Controller, id, &["--fmu", &config], None)
        }
    }
}

/// The part of every admission that depends on the scenario only.
fn admission_of(scenario: &Scenario) -> Admission {
    protocol::safety::run_admission(
        &scenario.params,
        &scenario.controller.config,
        &scenario.safety,
        scenario.control_period_s,
        scenario.timing.step_deadline_ms / 1e3,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_miss_names_the_samples_the_step_lacks_in_the_chains_order() {
        let mut slots = StepSlots::new(4);
        assert_eq!(missing(&slots), ["estimate", "reference", "command"]);
        slots.reference = Some(Reference::default());
        assert_eq!(missing(&slots), ["estimate", "command"]);
        slots.estimate = Some(Estimate::default());
        slots.command = Some(Command::default());
        assert!(missing(&slots).is_empty());
    }
}
