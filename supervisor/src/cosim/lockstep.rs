//! The supervisor's lockstep loop: ticks, collection of each step's samples, the gate, and the
//! handling of misses, crashes, hangs, swaps and control requests (see [`super`]).

use super::controllers::{Controllers, Kind, Pending, Trial, Why};
use super::fault_echo::FaultEcho;
use super::identity::{event_forgery, join_forgery};
use super::procs::{Exit, Procs};
use super::slots::{CHAIN, Early, PerRole, StepSlots, Verdict, judge};
use super::standby::Standby;
use super::{
    CoSimOptions, EXIT_CHECK_STEPS, GO_AHEAD, HUNG_DEADLINES, POLL, REPORT_GRACE, SLICE,
    SPAWN_AHEAD, TERMINATED,
};
use crate::catch_up;
use crate::role::{Role, parse_law};
use anyhow::{Result, anyhow, bail};
use bus::samples::{
    Admission, Command, ControlKind, ControlRequest, Estimate, Event, EventKind, Go, Header,
    JoinRequest, Measurement, PROTOCOL_VERSION, PlantTruth, Reference, StepTiming, Stop, Tick,
};
use bus::step_buffer::StepBuffer;
use bus::{Bus, Publisher, Subscriber, Trust, Waiter, Wake, Wakeable, cleanup_stale_nodes};
use sim::InstanceId;
use sim::Scenario;
use sim::decision;
use sim::gate::{Approved, Gate, Refusal};
use sim::lockstep::{GOAL_TOLERANCE, SampleSink, event, swap_schedule};
use sim::metrics::{MetricsAccumulator, Summary};
use sim::scenario::{ControllerSpec, ExecSpec};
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
    /// Commands: the supervisor sleeps on these under `--realtime` (each step waits for its
    /// decision there; otherwise it looks at them every [`POLL`]) ...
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
    fn guarded(&self) -> [&dyn Wakeable; 7] {
        let p = self;
        [&p.ticks, &p.measurements, &p.truths, &p.estimates, &p.references, &p.commands, &p.events]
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
            commands: bus.subscriber()?,
            events: bus.subscriber()?,
            control: bus.subscriber()?,
            joins: bus.subscriber()?,
            admissions: bus.publisher()?,
        })
    }
}

/// How long the plant's measurements must have stopped before a dead estimator's history is
/// complete (the plant stops a step after the estimator's last estimate).
const QUIET: Duration = Duration::from_millis(5);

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
    /// Samples of steps not collected yet (the planner publishes ahead, see `ballbot node` (the `cli` crate);
    /// the plant runs up to [`GO_AHEAD`] steps ahead).
    early: Early,
    /// Events of the nodes about steps not collected yet, logged when their step is.
    early_events: Vec<Event>,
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
            procs.spawn(role, fixed_instance(role), None, None)?;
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
            go_out: None,
            command_taken: false,
            plant_resumes: 0,
            ended: Vec::new(),
            failed_steps: BTreeMap::new(),
            echo: FaultEcho::default(),
            silent: PerRole::default(),
            running: false,
            current: 0,
            run_start: now,
            pacing_origin: now,
            paused: Duration::ZERO,
            step_start: now,
        })
    }

    /// Waits for every process, runs every step, and returns the summary.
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

    /// The summary of the steps run so far (every step once [`Self::run`] has returned it).
    pub fn summary(&mut self) -> Summary {
        let s = &mut self.summary;
        s.wall_time_s = self.run_start.elapsed().as_secs_f64();
        s.sim_time_s = s.steps as f64 * self.period;
        s.real_time_factor = s.sim_time_s / s.wall_time_s.max(1e-9);
        s.max_tilt_rad = self.metrics.max_tilt();
        s.time_to_goal_s = self.metrics.time_to_goal();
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

    /// Publishes the [`Go`] of `step`: with the supervisor's decision, or, without, leaving
    /// the step's actuation to the plant ([`sim::arbiter`]).
    fn publish_go(&mut self, step: u64, decided: Option<Approved>) -> Result<()> {
        let active = self.controllers.active();
        let go = Go {
            header: self.header(step),
            active_controller: active,
            active_pid: self.procs.pid_of(active).map_or(0, u64::from),
            decided: u64::from(decided.is_some()),
            tau_v: decided.map_or([0.0; 3], |a| a.tau_v),
            source: decided.map_or(InstanceId::NONE, |a| a.source),
        };
        self.ports.gos.publish(&go)?;
        self.go_out = Some(step);
        Ok(())
    }

    /// Lets the plant run ahead of the supervisor's decisions: publishes the undecided `Go` of
    /// every step up to [`GO_AHEAD`] steps after the current one (when half of them are used)
    /// whose boundary has nothing to do. The supervisor then decides each step beside the
    /// chain instead of in it.
    fn go_ahead(&mut self) -> Result<()> {
        let k = self.current;
        let Some(mut out) = self.go_out else { return Ok(()) };
        if out >= k + GO_AHEAD / 2 {
            return Ok(());
        }
        let last = (k + GO_AHEAD).min(self.steps);
        while out < last && self.keeps_going(out + 1) {
            out += 1;
            self.publish_go(out, None)?;
        }
        Ok(())
    }

    /// Whether the boundary of `step` has nothing to do: no process starting, restarting or
    /// due, no switch of the active controller, no pacing, not a restarted plant's first step.
    fn keeps_going(&self, step: u64) -> bool {
        step > self.plant_resumes
            && self.options.realtime.is_none()
            && self.ended.is_empty()
            && self.controllers.keeps_active(step, |id| self.procs.is_ready(id))
            && self.unready(step).next().is_none()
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
            let missing: Vec<&str> = [
                ("estimate", slots.estimate.is_none()),
                ("reference", slots.reference.is_none()),
                ("command", slots.command.is_none()),
            ]
            .iter()
            .filter_map(|(name, gone)| gone.then_some(*name))
            .collect();
            let subject = self.instance_of(culprit);
            let text = decision::deadline_miss(k, &missing, culprit.name());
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

    /// Before the decided `Go` of step `k`: starts scripted swaps' processes ahead of time, waits
    /// for every process the step needs, and switches the active controller when a swap is due.
    fn boundary(&mut self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
        self.start_scheduled(k)?;
        self.await_ready(w, k)?;
        self.expire_requests(k)?;
        let procs = &self.procs;
        if let Some((old, next)) = self.controllers.activate(k, |id| procs.is_ready(id)) {
            let why = match next.why {
                Why::Scheduled => String::new(),
                Why::Requested { step, at, .. } => format!(
                    ", requested at step {step}: {} steps, {:.1} ms later",
                    k - step,
                    at.elapsed().as_secs_f64() * 1e3
                ),
                Why::Restart => decision::REPLACING_FAILED.to_owned(),
            };
            let text = decision::swap(old, next.instance, &why, &next.kind.describe());
            self.emit(k, EventKind::Swap, next.instance, &text)?;
        }
        Ok(())
    }

    /// Starts the process of the next scripted swap when its step is about [`SPAWN_AHEAD`]
    /// of wall time after step `k`.
    fn start_scheduled(&mut self, k: u64) -> Result<()> {
        let ahead = self.steps_ahead(k);
        if let Some((due, spec)) = self.controllers.next_scheduled(k, ahead) {
            let id = self.controllers.new_instance();
            spawn_controller(&mut self.procs, id, &spec)?;
            let kind = Kind::Spawned(spec);
            let pending = Pending { instance: id, kind, due: Some(due), why: Why::Scheduled };
            self.controllers.add_pending(pending);
        }
        Ok(())
    }

    /// Steps that take about [`SPAWN_AHEAD`] of wall time at the current pace.
    fn steps_ahead(&self, k: u64) -> u64 {
        let per_step = match (k >= 100, self.options.realtime) {
            (true, _) => {
                (self.run_start.elapsed().saturating_sub(self.paused)).as_secs_f64() / k as f64
            }
            (false, Some(factor)) => self.period / factor,
            (false, None) => 20e-6,
        };
        (SPAWN_AHEAD.as_secs_f64() / per_step.max(1e-7)).ceil() as u64
    }

    /// With `--realtime`, sleeps until step `k` is due (never, for a time past any `Instant`),
    /// in slices of at most [`SLICE`], so that SIGINT and SIGTERM end the run at once.
    fn pace(&self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
        let Some(factor) = self.options.realtime else { return Ok(()) };
        let due = Duration::try_from_secs_f64(k as f64 * self.period / factor)
            .ok()
            .and_then(|after| self.pacing_origin.checked_add(after));
        loop {
            let wait = match due {
                Some(due) => match due.checked_duration_since(Instant::now()) {
                    Some(wait) if !wait.is_zero() => wait.min(SLICE),
                    _ => return Ok(()),
                },
                None => SLICE,
            };
            if w.wait(wait)? == Wake::Terminate {
                bail!("{TERMINATED} at step {k}, waiting for its time (--realtime)");
            }
        }
    }

    /// Processes that must be ready before the `Go` of `step`: restarted components, the
    /// controllers due by that step, and at start-up everyone.
    fn unready(&self, step: u64) -> impl Iterator<Item = InstanceId> + '_ {
        [InstanceId::PLANT, InstanceId::ESTIMATOR, InstanceId::PLANNER]
            .into_iter()
            .chain(std::iter::once(self.controllers.active()))
            .chain(self.controllers.due_by(step))
            .filter(|id| self.procs.is_running(*id) && !self.procs.is_ready(*id))
    }

    /// Notes every process that has exited since the last look (one `waitpid` per process:
    /// done when a wait times out, while waiting for processes, and every
    /// [`EXIT_CHECK_STEPS`] steps, not on every step).
    fn poll_exits(&mut self) {
        let noticed = Instant::now();
        let exits = self.procs.exited();
        let step = self.current;
        self.ended.extend(exits.into_iter().map(|exit| Ended { exit, hung: false, noticed, step }));
    }

    /// Waits (simulated time standing still) until [`Self::unready`] is empty, restarting what
    /// dies meanwhile; fails when a process is not ready within the start-up deadline.
    fn await_ready(&mut self, w: &mut Waiter<'_>, step: u64) -> Result<()> {
        self.handle_ended()?;
        if self.unready(step).next().is_none() {
            return Ok(());
        }
        let start = Instant::now();
        loop {
            self.drain_events()?;
            self.check_page()?;
            self.poll_exits();
            if !self.running
                && let Some(e) = self.ended.first()
            {
                bail!("the {} process {} during start-up", e.exit.role.name(), e.exit.describe());
            }
            self.handle_ended()?;
            if self.unready(step).next().is_none() {
                break;
            }
            let late = self
                .unready(step)
                .find(|id| self.procs.age(*id).is_some_and(|a| a > self.startup_deadline));
            if let Some(late) = late {
                let role = self.procs.role_of(late).map_or("?", Role::name);
                bail!(
                    "the {role} process (instance {late}) was not ready within {:?} \
                     (timing.startup_deadline_ms)",
                    self.startup_deadline
                );
            }
            if w.wait(Duration::from_millis(20))? == Wake::Terminate {
                bail!("{TERMINATED} while waiting for components");
            }
        }
        let waited = start.elapsed();
        self.paused += waited;
        self.pacing_origin += waited;
        Ok(())
    }

    /// Drops requested swaps whose process did not get ready within the start-up deadline.
    fn expire_requests(&mut self, k: u64) -> Result<()> {
        let stuck: Vec<InstanceId> = self
            .controllers
            .undue()
            .filter(|id| {
                !self.procs.is_ready(*id)
                    && self.procs.age(*id).is_some_and(|a| a > self.startup_deadline)
            })
            .collect();
        for id in stuck {
            self.procs.kill(id);
            if let Some(Pending { kind, why: Why::Requested { by, .. }, .. }) =
                self.controllers.drop_pending(id)
            {
                let text = format!(
                    "refused: swap to {} failed, controller {id} not ready within {:?}",
                    kind.describe(),
                    self.startup_deadline
                );
                self.emit(k, EventKind::Info, by, &text)?;
            }
        }
        Ok(())
    }

    /// Collects step `k` until it is complete, its deadline passes, or the component it waits
    /// for has died. The plant's outputs are waited for beyond the deadline (a late plant is a
    /// miss), and a dead or hung plant is restarted and the step retried. Returns whether the
    /// plant missed the deadline.
    fn collect_plant(&mut self, w: &mut Waiter<'_>, slots: &mut StepSlots) -> Result<bool> {
        let k = slots.step;
        let mut deadline = self.step_start + self.step_deadline;
        let mut missed = false;
        let mut silent = 0;
        loop {
            slots.heard.plant = false;
            self.collect(w, slots, deadline)?;
            if slots.plant_done() {
                return Ok(missed);
            }
            let hung = if let Some(i) = self.ended.iter().position(|e| e.exit.role == Role::Plant) {
                self.ended.remove(i)
            } else {
                missed = true;
                let text = decision::deadline_miss(k, &["plant output"], Role::Plant.name());
                self.emit(k, EventKind::DeadlineMiss, InstanceId::PLANT, &text)?;
                let waited = self.step_start.elapsed().as_secs_f64() * 1e3;
                let text = format!("step {k}: waited {waited:.1} ms for the plant");
                self.emit(k, EventKind::Info, InstanceId::PLANT, &text)?;
                silent = if slots.heard.plant { 0 } else { silent + 1 };
                if silent < HUNG_DEADLINES {
                    deadline += self.step_deadline;
                    continue;
                }
                let Some(exit) = self.procs.kill(InstanceId::PLANT) else {
                    bail!("step {k}: the plant process is gone");
                };
                Ended { exit, hung: true, noticed: Instant::now(), step: k }
            };
            self.restart(hung)?;
            self.await_ready(w, k)?;
            // The new plant replayed the steps before k: it runs k on the decided actuation
            // of k - 1, and may run k + 1 on its own.
            self.publish_go(k, Some(self.approved))?;
            self.go_ahead()?;
            deadline = Instant::now() + self.step_deadline;
        }
    }

    /// Sleeps and drains until the step is complete, `deadline` passes, or the first component
    /// of the chain still owing its output has ended.
    fn collect(
        &mut self,
        w: &mut Waiter<'_>,
        slots: &mut StepSlots,
        deadline: Instant,
    ) -> Result<()> {
        loop {
            self.drain(slots)?;
            self.check_page()?;
            if slots.complete() {
                return Ok(());
            }
            if let Some(culprit) = slots.culprit()
                && self.has_ended(culprit)
            {
                return Ok(());
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            let slice = if self.options.realtime.is_some() { SLICE } else { POLL };
            match w.wait((deadline - now).min(slice))? {
                Wake::Terminate => bail!("{TERMINATED} at step {}", slots.step),
                Wake::Timeout => self.poll_exits(),
                Wake::Notified => {}
            }
        }
    }

    /// Ends the run, with an event and a message, if the run's doorbell page was truncated
    /// (by another process: see `bus::page_guard`): no ring reaches anyone any more.
    fn check_page(&mut self) -> Result<()> {
        let bells = self.ports.events.doorbells();
        if !bells.truncated() {
            return Ok(());
        }
        let text = format!(
            "the run's doorbell page {} was truncated by another process: the run cannot go on",
            bells.path().display()
        );
        self.emit(self.current, EventKind::Foreign, InstanceId::NONE, &text)?;
        bail!("step {}: {text}", self.current)
    }

    /// Whether the process serving `role` has ended.
    fn has_ended(&self, role: Role) -> bool {
        let id = self.instance_of(role);
        self.ended.iter().any(|e| e.exit.role == role && e.exit.instance == id)
    }

    /// Takes every sample waiting, keeps those of the step (and of the next, for later),
    /// judges commands.
    fn drain(&mut self, slots: &mut StepSlots) -> Result<()> {
        let p = self.ports;
        let (k, early) = (slots.step, &mut self.early);
        let heard = &mut slots.heard;
        take_into(&p.ticks, &mut early.ticks, &mut heard.plant, k)?;
        take_into(&p.measurements, &mut early.measurements, &mut heard.plant, k)?;
        take_into(&p.truths, &mut early.truths, &mut heard.plant, k)?;
        take_into(&p.estimates, &mut early.estimates, &mut heard.estimator, k)?;
        take_into(&p.references, &mut early.references, &mut heard.planner, k)?;
        let at = self.step_start.elapsed().as_nanos() as u64;
        slots.fill_from(early, at);
        let mut commands = std::mem::take(&mut early.commands);
        let (procs, mut forged) = (&self.procs, Vec::new());
        p.commands.drain_from(|c, origin| {
            let (step, sender) = (c.header.step, c.header.sender);
            if procs.is_running(sender) && !procs.owns(sender, origin) {
                forged.push(format!(
                    "ignored a command for step {step} claiming instance {sender} from pid \
                     {origin}: not that instance's process"
                ));
            } else {
                commands.push(c);
            }
        })?;
        for why in forged {
            self.emit(k, EventKind::Foreign, InstanceId::NONE, &why)?;
        }
        let active = self.controllers.active();
        let mut refused = Vec::new();
        for c in commands {
            let sender = c.header.sender;
            if sender == active {
                slots.heard.controller = true;
            }
            let known = self.controllers.is_known(sender);
            if c.header.step > k && c.header.step <= k + GO_AHEAD && known {
                self.early.commands.push(c);
                continue;
            }
            match judge(&c, k, active, |id| self.controllers.is_known(id), slots.command.is_some())
            {
                Verdict::Accept => slots.put_command(c, at),
                Verdict::Ignore => {}
                Verdict::Refuse(reason) => refused.push((sender, reason)),
            }
        }
        for (sender, reason) in refused {
            self.summary.faults += 1;
            self.emit(k, EventKind::CommandRefused, sender, &reason)?;
        }
        self.drain_events()?;
        self.report_foreign()
    }

    /// Logs each publisher the supervisor's subscribers refused since the last call.
    fn report_foreign(&mut self) -> Result<()> {
        for foreign in self.ports.guarded().iter().flat_map(|s| s.take_foreign()) {
            self.emit(self.current, EventKind::Foreign, InstanceId::NONE, &foreign.describe())?;
        }
        Ok(())
    }

    /// Samples the supervisor's subscribers refused in the whole run.
    fn foreign_samples(&self) -> u64 {
        self.ports.guarded().iter().map(|s| s.refused()).sum()
    }

    /// Takes events (components announcing themselves) and control requests.
    fn drain_events(&mut self) -> Result<()> {
        let (mut events, me) = (Vec::new(), std::process::id());
        self.ports.events.drain_from(|e, origin| {
            if origin != me {
                events.push((e, origin));
            }
        })?;
        for (e, origin) in events {
            let (procs, controllers) = (&self.procs, &self.controllers);
            let known =
                |id| controllers.is_known(id) || CHAIN.iter().any(|r| fixed_instance(*r) == id);
            let running = |id| procs.is_running(id);
            let owns = |id, pid| procs.owns(id, pid);
            if let Some(why) = event_forgery(&e, origin, known, running, owns) {
                self.emit(self.current, EventKind::Foreign, InstanceId::NONE, &why)?;
                continue;
            }
            // Logged at the step it arrived in (a node does not know the step when it starts),
            // or at its own step if that is later (a node of the chain running ahead): then
            // when the supervisor gets to that step.
            let step = e.header.step.max(self.current);
            let e = Event { header: Header { sender: e.header.sender, ..self.header(step) }, ..e };
            if step > self.current {
                self.early_events.push(e);
            } else {
                self.sink.record(&e);
            }
            if e.kind == EventKind::ComponentStart as u64 {
                self.procs.mark_ready(e.subject);
            }
            // A node whose step failed exits after its report: it has ended now, so that the
            // step is not waited for and the restart happens at the step of the failure.
            if e.kind == EventKind::ComponentFault as u64 {
                self.echo.echo(e.header.sender, e.text());
            }
            if e.kind == EventKind::ComponentFault as u64
                && self.failed_steps.insert(e.header.sender, e.text().to_owned()).is_none()
                && let Some(exit) = self.procs.end(e.header.sender, REPORT_GRACE)
            {
                self.ended.push(Ended { exit, hung: false, noticed: Instant::now(), step });
            }
        }
        let mut joins = Vec::new();
        self.ports.joins.drain_from(|j, origin| joins.push((j, origin)))?;
        for (j, origin) in joins {
            self.on_join(&j, origin)?;
        }
        let mut requests = Vec::new();
        self.ports.control.drain(|r| requests.push(r))?;
        for r in requests {
            self.on_control(&r)?;
        }
        Ok(())
    }

    /// Answers a controller's join request, published from process `origin`: admitted if it
    /// speaks this protocol version and is an instance this supervisor started, or an attach
    /// id (then it becomes a standby). One that does not come from the process of the instance
    /// it names ([`join_forgery`]) is not answered at all (an answer would be addressed to
    /// that instance), only logged.
    fn on_join(&mut self, join: &JoinRequest, origin: u32) -> Result<()> {
        let (k, id) = (self.current, join.header.sender);
        self.sink.record(&JoinRequest { header: Header { sender: id, ..self.header(k) }, ..*join });
        let procs = &self.procs;
        let known = self.controllers.is_known(id);
        if let Some(why) = join_forgery(join, origin, known, |id, pid| procs.owns(id, pid)) {
            let text = format!("ignored a join request for instance {id}: {why}");
            return self.emit(k, EventKind::Foreign, InstanceId::NONE, &text);
        }
        let refusal = if join.protocol_version != PROTOCOL_VERSION {
            Some(format!(
                "it speaks controller protocol version {}, this run speaks version {PROTOCOL_VERSION}",
                join.protocol_version
            ))
        } else if self.controllers.is_known(id) && !self.controllers.is_retired(id) {
            None
        } else if id.is_attached() && !self.controllers.is_known(id) {
            self.controllers.attach(id, join.text());
            self.procs.attach(id, origin);
            self.trust.admit(origin);
            let text = format!("controller {id} attached as a standby: {}", join.text());
            self.emit(k, EventKind::Info, id, &text)?;
            None
        } else {
            Some(format!("instance {id} was neither started by this run nor an attach id"))
        };
        let answer = Admission {
            header: self.header(k),
            instance: id,
            admitted: u64::from(refusal.is_none()),
            takes_over: u64::from(id != InstanceId::FIRST_CONTROLLER),
            ..self.admission
        };
        let answer = answer.with_text(refusal.as_deref().unwrap_or_default());
        self.sink.record(&answer);
        self.ports.admissions.publish(&answer)?;
        let Some(reason) = refusal else { return Ok(()) };
        let text = format!("refused controller {id}: {reason}");
        self.summary.faults += 1;
        self.emit(k, EventKind::CommandRefused, id, &text)?;
        if id == self.controllers.active() && !self.running {
            bail!("the run's controller `{}` was refused: {reason}", join.text());
        }
        if let Some(Pending { why: Why::Requested { by, .. }, .. }) =
            self.controllers.drop_pending(id)
        {
            self.emit(k, EventKind::Info, by, &format!("refused: controller {id}: {reason}"))?;
        }
        Ok(())
    }

    /// Answers a control request with `Info` events whose subject is the requester.
    fn on_control(&mut self, request: &ControlRequest) -> Result<()> {
        let (k, by) = (self.current, request.header.sender);
        let kind = ControlKind::from_u64(request.kind);
        if kind == Some(ControlKind::List) {
            return self.list_processes(by);
        }
        if self.controllers.request_pending() {
            return self.emit(k, EventKind::Info, by, "refused: a swap is already under way");
        }
        let why = Why::Requested { by, step: k, at: Instant::now() };
        let spec = match kind {
            Some(ControlKind::Swap) => parse_law(request.text()).map(ControllerSpec::Law),
            Some(ControlKind::SwapExec) => serde_json::from_str::<ExecSpec>(request.text())
                .map(ControllerSpec::Exec)
                .map_err(|e| anyhow!("malformed exec request: {e}")),
            Some(ControlKind::SwapTo) => return self.swap_to_standby(request.text(), why),
            Some(ControlKind::List) | None => Err(anyhow!("unknown request kind {}", request.kind)),
        };
        let spec = match spec {
            Ok(spec) => spec,
            Err(e) => return self.emit(k, EventKind::Info, by, &format!("refused: {e:#}")),
        };
        let id = self.controllers.new_instance();
        if let Err(e) = spawn_controller(&mut self.procs, id, &spec) {
            return self.emit(k, EventKind::Info, by, &format!("refused: {e:#}"));
        }
        let kind = Kind::Spawned(spec);
        let text = format!("accepted: controller {id} ({}) starting", kind.describe());
        self.controllers.add_pending(Pending { instance: id, kind, due: None, why });
        self.emit(k, EventKind::Info, by, &text)
    }

    /// Makes the attached standby named by `text` (its instance id) active at the next step
    /// boundary.
    fn swap_to_standby(&mut self, text: &str, why: Why) -> Result<()> {
        let (k, by) = (
            self.current,
            match why {
                Why::Requested { by, .. } => by,
                _ => InstanceId::SUPERVISOR,
            },
        );
        let promoted = text
            .trim()
            .parse::<InstanceId>()
            .ok()
            .and_then(|id| self.controllers.promote(id, why).map(|()| id));
        let text = match promoted {
            Some(id) => format!("accepted: standby controller {id} becomes active"),
            None => {
                let standbys: Vec<String> =
                    self.controllers.standbys().map(|(id, _)| id.to_string()).collect();
                format!(
                    "refused: `{text}` is not a standby controller (standbys: [{}])",
                    standbys.join(", ")
                )
            }
        };
        self.emit(k, EventKind::Info, by, &text)
    }

    /// Answers `ballbot ps`: one event per process (role, instance, pid, state, what it is),
    /// then `end`. Published only: the answer is not part of the run's log.
    fn list_processes(&mut self, by: InstanceId) -> Result<()> {
        let mut lines = Vec::new();
        for (role, id, pid, ready) in self.procs.list() {
            let state = if role != Role::Controller {
                if ready { "running" } else { "starting" }
            } else if id == self.controllers.active() {
                "active"
            } else if self.controllers.is_retired(id) {
                "retiring"
            } else if self.controllers.standbys().any(|(s, _)| *s == id) {
                "standby"
            } else if ready {
                "ready"
            } else {
                "starting"
            };
            let what = match role {
                Role::Controller => self.controllers.describe(id),
                _ => String::new(),
            };
            lines.push(format!("{}\t{id}\t{pid}\t{state}\t{what}", role.name()));
        }
        lines.push("end".to_owned());
        for line in lines {
            let e = event(self.current, self.period, EventKind::Info, by, &line);
            self.ports.events_out.publish(&e)?;
        }
        Ok(())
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

    /// Counts deadlines a blamed component stayed completely silent; kills it when hung.
    fn check_hung(&mut self, slots: &StepSlots) {
        let culprit = slots.culprit();
        for role in CHAIN[1..].iter().copied() {
            let id = self.instance_of(role);
            let blamed = culprit == Some(role) && self.procs.is_running(id);
            let silent = &mut self.silent[role];
            *silent = if blamed && !slots.heard[role] { *silent + 1 } else { 0 };
            if *silent >= HUNG_DEADLINES {
                *silent = 0;
                if let Some(exit) = self.procs.end_hung(id, REPORT_GRACE) {
                    let step = self.current;
                    self.ended.push(Ended { exit, hung: true, noticed: Instant::now(), step });
                }
            }
        }
    }

    /// Restarts (or forgets) every process that has ended.
    fn handle_ended(&mut self) -> Result<()> {
        let k = self.current;
        let due: Vec<Ended> = self.ended.extract_if(.., |e| e.step <= k).collect();
        for e in due {
            let id = e.exit.instance;
            let expected = e.exit.role == Role::Controller
                && self.controllers.is_retired(id)
                && e.exit.success();
            if expected {
                continue;
            }
            if self.controllers.drop_standby(id) {
                let text = format!("standby controller {id} {}", e.exit.describe());
                self.emit(k, EventKind::Info, id, &text)?;
                continue;
            }
            if self.controllers.pending(id).is_some_and(|p| p.why != Why::Restart) {
                self.drop_failed_swap(e)?;
                continue;
            }
            if let Some(trial) = self.controllers.revert(id) {
                self.undo_failed_swap(e, trial)?;
                continue;
            }
            let relevant = e.exit.role != Role::Controller
                || id == self.controllers.active()
                || self.controllers.pending(id).is_some();
            if relevant {
                self.restart(e)?;
            } else {
                let text = format!("retired controller {id} {}", e.exit.describe());
                self.emit(k, EventKind::Info, id, &text)?;
            }
        }
        Ok(())
    }

    /// A swap's new controller ended before it took over: the swap is dropped, the active
    /// controller stays (its restart budget is not charged), and a requester is told why.
    fn drop_failed_swap(&mut self, e: Ended) -> Result<()> {
        let (k, id, active) = (self.current, e.exit.instance, self.controllers.active());
        let Some(pending) = self.controllers.drop_pending(id) else { return Ok(()) };
        let cause = match self.failed_steps.remove(&id) {
            Some(_) => decision::FAILED_STEP.to_owned(),
            None => e.exit.describe(),
        };
        // The cause first: an event's text is cut at samples::TEXT_LEN bytes.
        let text = format!(
            "controller {id} {cause} before it took over; controller {active} stays active \
             (swap to {})",
            pending.kind.describe()
        );
        self.summary.faults += 1;
        self.emit(k, EventKind::ComponentFault, id, &text)?;
        if let Why::Requested { by, .. } = pending.why {
            self.emit(k, EventKind::Info, by, &format!("refused: {text}"))?;
        }
        Ok(())
    }

    /// A requested swap's new controller ended at its first active step, before it commanded
    /// one: the old one, still running, is active again (a `Swap` back), and the requester
    /// is told why.
    fn undo_failed_swap(&mut self, e: Ended, trial: Trial) -> Result<()> {
        let (k, id, old) = (self.current, e.exit.instance, trial.old);
        let report = self.failed_steps.remove(&id);
        let cause = match report {
            Some(_) => decision::FAILED_STEP.to_owned(),
            None if e.hung => format!("hung (no output for {HUNG_DEADLINES} deadlines)"),
            None => e.exit.describe(),
        };
        let text = format!("controller {id} {cause} taking over; controller {old} is active again");
        self.summary.faults += 1;
        self.emit(k, EventKind::ComponentFault, id, &text)?;
        let back =
            decision::swap(id, old, ", undoing a failed swap", &self.controllers.describe(old));
        self.emit(k, EventKind::Swap, old, &back)?;
        // The requester gets the failed step's own words when there are some (a Python
        // exception), the active controller first: an event's text is cut at TEXT_LEN bytes.
        let told = match report {
            Some(report) => format!("refused: controller {old} is active again; {report}"),
            None => format!("refused: {text}"),
        };
        self.emit(k, EventKind::Info, trial.by, &told)
    }

    /// The ticks of every step the plant completed (its tick, truth and measurement are in):
    /// the decided steps', and those it ran ahead on its own.
    fn plant_history(&mut self) -> Vec<Tick> {
        let done = self.standby.measurements().len();
        let mut ticks = self.standby.ticks()[..done].to_vec();
        let e = &self.early;
        while let Some(t) = e.ticks.get(ticks.len() as u64) {
            let step = t.header.step;
            if !(e.measurements.has(step) && e.truths.has(step)) {
                break;
            }
            ticks.push(*t);
        }
        ticks
    }

    /// Every measurement the plant published: the decided steps', and those it ran ahead. The
    /// plant runs at most one step past the dead estimator's last estimate (the next needs a
    /// command, which needs an estimate), so its measurements are taken until none has come
    /// for [`QUIET`]. If the dead estimator did not answer the last one and the supervisor has
    /// not decided that step, it is the new estimator's first live input.
    fn estimator_history(&mut self) -> Result<catch_up::History> {
        let mut measurements = self.standby.measurements().to_vec();
        let mut quiet_since = Instant::now();
        loop {
            let early = &mut self.early;
            let before = early.measurements.len();
            self.ports.measurements.drain(|m| early.measurements.push(m, None))?;
            self.ports.estimates.drain(|e| early.estimates.push(e, None))?;
            if early.measurements.len() != before {
                quiet_since = Instant::now();
            } else if quiet_since.elapsed() >= QUIET {
                break;
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        while let Some(m) = self.early.measurements.get(measurements.len() as u64) {
            measurements.push(*m);
        }
        let last = measurements.last().map_or(0, |m| m.header.step);
        let last_is_live = last > self.current && !self.early.estimates.has(last);
        Ok(catch_up::History { bytes: catch_up::encode(&measurements), last_is_live })
    }

    /// The first step whose actuation the supervisor still decides: the plant runs a step on
    /// its own when its undecided `Go` is out and the command of the step before passed the
    /// gate's check.
    fn first_step_to_decide(&self) -> u64 {
        let (k, active) = (self.current, self.controllers.active());
        let check = self.gate.command_check();
        let passed = |step: u64| {
            (step == k && self.command_taken)
                || (step > k
                    && self.early.commands.iter().any(|c| {
                        c.header.step == step && check.check(step, active, Some(c)).is_ok()
                    }))
        };
        let mut step = k + 1;
        while self.go_out.is_some_and(|out| step <= out) && passed(step - 1) {
            step += 1;
        }
        step
    }

    /// Logs the fault of an ended process and starts its replacement: the plant and the
    /// estimator with the history of their inputs, a controller as a new instance that takes
    /// over at the first step the plant cannot run on its own ([`Self::first_step_to_decide`]).
    fn restart(&mut self, e: Ended) -> Result<()> {
        let k = self.current;
        let Ended { exit, hung, noticed, .. } = e;
        let role = exit.role;
        let report = self.failed_steps.remove(&exit.instance);
        let cause = if hung {
            format!("hung (no output for {HUNG_DEADLINES} deadlines) and was killed")
        } else if report.is_some() {
            decision::FAILED_STEP.to_owned()
        } else {
            exit.describe()
        };
        let after_tick = noticed.saturating_duration_since(self.step_start).as_secs_f64() * 1e3;
        let restarts = self.procs.restarts(role) + 1;
        let max = self.procs.max_restarts();
        let text = decision::component_fault(role.name(), exit.instance, &cause, k, restarts, max);
        self.summary.faults += 1;
        self.emit(k, EventKind::ComponentFault, exit.instance, &text)?;
        let text = format!(
            "{} {}: its end noticed {after_tick:.1} ms after the tick of step {k}",
            role.name(),
            exit.instance
        );
        self.emit(k, EventKind::Info, exit.instance, &text)?;
        // The component's own words, when it reported its failure.
        let last = report.unwrap_or_else(|| format!("{} {} {cause}", role.name(), exit.instance));
        self.procs.charge_restart(role, k, &last)?;
        cleanup_stale_nodes()?;
        match role {
            Role::Plant => {
                let history = self.plant_history();
                self.plant_resumes = history.len() as u64;
                // The commands the old plant was waiting for are gone: the new one's first
                // step is decided by the supervisor.
                self.go_out = None;
                let history = catch_up::History::replay(&history);
                self.procs.spawn(role, InstanceId::PLANT, None, Some(history))
            }
            Role::Estimator => {
                let history = self.estimator_history()?;
                self.procs.spawn(role, InstanceId::ESTIMATOR, None, Some(history))
            }
            Role::Planner => self.procs.spawn(role, InstanceId::PLANNER, None, None),
            Role::Controller => {
                let pending = self.controllers.drop_pending(exit.instance);
                let (spec, due, why) = match pending {
                    Some(Pending { kind: Kind::Spawned(spec), due, why, .. }) => (spec, due, why),
                    _ => (
                        self.controllers.replacement(),
                        Some(self.first_step_to_decide()),
                        Why::Restart,
                    ),
                };
                let id = self.controllers.new_instance();
                spawn_controller(&mut self.procs, id, &spec)?;
                let kind = Kind::Spawned(spec);
                self.controllers.add_pending(Pending { instance: id, kind, due, why });
                Ok(())
            }
        }
    }
}

/// Moves every sample waiting on `subscriber` into `buffer` (those of steps before `k` are
/// stale) and notes whether its role was `heard`.
fn take_into<T: bus::Sample>(
    subscriber: &Subscriber<T>,
    buffer: &mut StepBuffer<T>,
    heard: &mut bool,
    k: u64,
) -> Result<()> {
    if subscriber.drain(|s| buffer.push(s, Some(k)))? > 0 {
        *heard = true;
    }
    Ok(())
}

/// Starts controller `id` as `spec` says: `ballbot node controller --law ...` or the external
/// program.
fn spawn_controller(procs: &mut Procs, id: InstanceId, spec: &ControllerSpec) -> Result<()> {
    match spec {
        ControllerSpec::Law(law) => procs.spawn(Role::Controller, id, Some(law.name()), None),
        ControllerSpec::Exec(exec) => procs.spawn_exec(id, exec),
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
