//! The multi-process co-simulation: the supervisor launches one process per component, drives
//! the lockstep over iceoryx2 and enforces every step's deadline (DESIGN.md).
//!
//! Step `k`: publish [`Tick`] `k` (carrying the actuation approved for `k - 1`); wait, asleep on
//! the subscribers' listeners, until measurement, truth, estimate, reference and command of step
//! `k` are in, or the step's deadline passes; log them in lockstep order; check the command
//! ([`sim::gate::Gate`]); go on to `k + 1`.

use crate::roles::Role;
use anyhow::{Context, Result, anyhow, bail};
use bus::samples::{
    Command, Estimate, Event, EventKind, Header, Measurement, PlantTruth, Reference, StepTiming,
    Stop, Tick,
};
use bus::{
    Bus, RunId, SUPERVISOR_ROLE, Sample, Subscriber, Wake, Wakeable, cleanup_stale_nodes,
    with_waiter,
};
use sim::Scenario;
use sim::gate::{Approved, Gate};
use sim::lockstep::{GOAL_TOLERANCE, SampleSink, event, tick};
use sim::metrics::{MetricsAccumulator, Summary};
use sim::reference::ReferenceSource;
use sim::stages::instance;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// How a multi-process run is driven.
#[derive(Clone, Debug, Default)]
pub struct CoSimOptions {
    /// Pace steps to the wall clock at this factor (1.0 = real time); as fast as possible when
    /// absent.
    pub realtime: Option<f64>,
    /// Extra arguments per role, for tests (e.g. `--slow-ms`).
    pub extra_args: Vec<(Role, Vec<String>)>,
    /// Use this run id instead of a generated one.
    pub run_id: Option<String>,
}

/// The component processes of a run; killed if still alive when dropped.
struct Children(Vec<(Role, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        for (_, child) in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Children {
    /// Waits up to `timeout` for every child to exit on its own.
    fn join(&mut self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        for (_, child) in &mut self.0 {
            while Instant::now() < deadline {
                if matches!(child.try_wait(), Ok(Some(_))) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }

    /// The first child that has exited, if any.
    fn dead(&mut self) -> Option<Role> {
        self.0.iter_mut().find_map(|(role, c)| matches!(c.try_wait(), Ok(Some(_))).then_some(*role))
    }
}

fn spawn(role: Role, scenario: &Path, run: &RunId, id: u64, extra: &[String]) -> Result<Child> {
    let exe = std::env::current_exe().context("locating the ballbot executable")?;
    std::process::Command::new(exe)
        .args(["node", role.name(), "--run-id", run.as_str(), "--instance", &id.to_string()])
        .arg("--scenario")
        .arg(scenario)
        .args(extra)
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("starting the {} process", role.name()))
}

/// The samples of one step as they arrive.
#[derive(Default)]
struct StepSlots {
    measurement: Option<Measurement>,
    truth: Option<PlantTruth>,
    estimate: Option<Estimate>,
    reference: Option<Reference>,
    command: Option<Command>,
    arrival_ns: [u64; 4],
}

impl StepSlots {
    fn complete(&self) -> bool {
        self.measurement.is_some()
            && self.truth.is_some()
            && self.estimate.is_some()
            && self.reference.is_some()
            && self.command.is_some()
    }
}

/// Keeps `sample` if it is of step `k`; counts anything else.
fn take<T: Sample>(
    sub: &Subscriber<T>,
    k: u64,
    slot: &mut Option<T>,
    stray: &mut Vec<T>,
) -> Result<()> {
    sub.drain(|s| {
        if s.header().step == k && slot.is_none() {
            *slot = Some(s);
        } else {
            stray.push(s);
        }
    })?;
    Ok(())
}

/// Runs a scenario as separate processes, sending every sample to `sink`.
pub fn run_multi_process<S: SampleSink>(
    scenario_path: &Path,
    scenario: &Scenario,
    sink: &mut S,
    options: &CoSimOptions,
) -> Result<Summary> {
    let started = Instant::now();
    let cleaned = cleanup_stale_nodes()?;
    let _ = cleaned;
    let run = match &options.run_id {
        Some(id) => RunId::new(id)?,
        None => RunId::generate(),
    };
    let bus = Bus::open(&run, SUPERVISOR_ROLE, instance::SUPERVISOR)?;
    let ticks = bus.publisher::<Tick>()?;
    let stops = bus.publisher::<Stop>()?;
    let measurements = bus.subscriber::<Measurement>()?;
    let truths = bus.subscriber::<PlantTruth>()?;
    let estimates = bus.subscriber::<Estimate>()?;
    let references = bus.subscriber::<Reference>()?;
    let commands = bus.subscriber::<Command>()?;
    let events = bus.subscriber::<Event>()?;
    let timings = bus.publisher::<StepTiming>()?;

    let path: PathBuf = scenario_path.to_path_buf();
    let extra = |role: Role| {
        options
            .extra_args
            .iter()
            .filter(|(r, _)| *r == role)
            .flat_map(|(_, a)| a.clone())
            .collect::<Vec<_>>()
    };
    let roles = [
        (Role::Plant, instance::PLANT),
        (Role::Estimator, instance::ESTIMATOR),
        (Role::Planner, instance::PLANNER),
        (Role::Controller, instance::CONTROLLER),
    ];
    let mut children = Children(Vec::new());
    for (role, id) in roles {
        children.0.push((role, spawn(role, &path, &run, id, &extra(role))?));
    }

    // The supervisor plans too (cheaply, for the goal and the viewer); the planner process
    // publishes the reference the controller uses.
    let goal = ReferenceSource::plan(scenario).map_err(|e| anyhow!("{e}"))?.goal();
    let period = scenario.control_period_s;
    let mut gate = Gate::new(scenario).map_err(|e| anyhow!("{e}"))?;
    let mut metrics = MetricsAccumulator::new(period, goal, GOAL_TOLERANCE);
    let mut summary = Summary { scenario: scenario.name.clone(), ..Summary::default() };
    summary.controller = format!("{:?}", scenario.controller.law);
    let step_deadline = Duration::from_secs_f64(scenario.timing.step_deadline_ms / 1e3);
    let startup_deadline = Duration::from_secs_f64(scenario.timing.startup_deadline_ms / 1e3);
    let steps = scenario.steps();

    // The supervisor sleeps only on the last sample of a step (the command) and on events: the
    // other samples of the step are already in their buffers when the command arrives, and
    // waking on each of them would cost a context switch per sample on a 2-core machine.
    let sources: [&dyn Wakeable; 2] = [&commands, &events];
    let outcome = with_waiter(&sources, |waiter| -> Result<()> {
        // Start-up: every component announces itself with a ComponentStart event.
        let mut ready = 0;
        let startup_end = Instant::now() + startup_deadline;
        while ready < roles.len() {
            events.drain(|e| {
                if e.kind == EventKind::ComponentStart as u64 {
                    ready += 1;
                }
            })?;
            if ready >= roles.len() {
                break;
            }
            if let Some(role) = children.dead() {
                bail!("the {} process exited during start-up", role.name());
            }
            let now = Instant::now();
            if now >= startup_end {
                bail!(
                    "components not ready within {:?} ({ready} of {})",
                    startup_deadline,
                    roles.len()
                );
            }
            if waiter.wait((startup_end - now).min(Duration::from_millis(50)))? == Wake::Terminate {
                bail!("terminated during start-up");
            }
        }

        let active = instance::CONTROLLER;
        let mut approved =
            Approved { tau_v: [0.0; 3], source: instance::SUPERVISOR, refusal: None };
        let mut last_estimate = Estimate::default();
        let mut last_reference = Reference::default();
        let mut strays: (
            Vec<Measurement>,
            Vec<PlantTruth>,
            Vec<Estimate>,
            Vec<Reference>,
            Vec<Command>,
        ) = Default::default();
        let run_start = Instant::now();
        for k in 0..=steps {
            if let Some(factor) = options.realtime {
                let due = run_start + Duration::from_secs_f64(k as f64 * period / factor);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            let t = tick(k, period, &approved, active);
            let step_start = Instant::now();
            ticks.publish(&t)?;
            sink.record(&t);
            let deadline = step_start + step_deadline;
            let mut slots = StepSlots::default();
            let last = k == steps;
            loop {
                let before = [
                    slots.measurement.is_some(),
                    slots.estimate.is_some(),
                    slots.reference.is_some(),
                    slots.command.is_some(),
                ];
                take(&measurements, k, &mut slots.measurement, &mut strays.0)?;
                take(&truths, k, &mut slots.truth, &mut strays.1)?;
                take(&estimates, k, &mut slots.estimate, &mut strays.2)?;
                take(&references, k, &mut slots.reference, &mut strays.3)?;
                take(&commands, k, &mut slots.command, &mut strays.4)?;
                let after = [
                    slots.measurement.is_some(),
                    slots.estimate.is_some(),
                    slots.reference.is_some(),
                    slots.command.is_some(),
                ];
                for i in 0..4 {
                    if after[i] && !before[i] {
                        slots.arrival_ns[i] = step_start.elapsed().as_nanos() as u64;
                    }
                }
                events.drain(|e| sink.record(&e))?;
                let done = if last {
                    slots.measurement.is_some()
                        && slots.truth.is_some()
                        && slots.estimate.is_some()
                        && slots.reference.is_some()
                } else {
                    slots.complete()
                };
                if done {
                    break;
                }
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                // The last step has no command to wake on: poll briefly instead.
                let nap = if last { Duration::from_micros(50) } else { deadline - now };
                if waiter.wait(nap.min(deadline - now))? == Wake::Terminate {
                    bail!("terminated at step {k}");
                }
            }
            strays.4.retain(|c| c.header.sender != active || c.header.step > k);
            let (Some(measurement), Some(truth)) = (slots.measurement, slots.truth) else {
                let dead = children
                    .dead()
                    .map_or("no process died".into(), |r| format!("the {} process died", r.name()));
                bail!("step {k}: no plant output within {step_deadline:?} ({dead})");
            };
            sink.record(&measurement);
            sink.record(&truth);
            let estimate = slots.estimate.unwrap_or(last_estimate);
            let reference = slots.reference.unwrap_or(last_reference);
            if let Some(e) = &slots.estimate {
                sink.record(e);
            }
            if let Some(r) = &slots.reference {
                sink.record(r);
            }
            metrics.add(&truth, &reference);
            last_estimate = estimate;
            last_reference = reference;
            timings.publish(&StepTiming {
                header: Header {
                    step: k,
                    sim_time: k as f64 * period,
                    sender: instance::SUPERVISOR,
                },
                stage_ns: slots.arrival_ns,
                step_ns: step_start.elapsed().as_nanos() as u64,
            })?;
            sink.record(&StepTiming {
                header: Header {
                    step: k,
                    sim_time: k as f64 * period,
                    sender: instance::SUPERVISOR,
                },
                stage_ns: slots.arrival_ns,
                step_ns: step_start.elapsed().as_nanos() as u64,
            });
            if last {
                break;
            }
            if let Some(c) = &slots.command {
                sink.record(c);
            }
            if slots.estimate.is_none() || slots.reference.is_none() || slots.command.is_none() {
                summary.deadline_misses += 1;
                let missing = [
                    ("estimate", slots.estimate.is_none()),
                    ("reference", slots.reference.is_none()),
                    ("command", slots.command.is_none()),
                ]
                .iter()
                .filter(|(_, m)| *m)
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ");
                sink.record(&event(
                    k,
                    period,
                    EventKind::DeadlineMiss,
                    active,
                    &format!("missing {missing} after {step_deadline:?}"),
                ));
            }
            let estimate = Estimate { header: Header { step: k, ..estimate.header }, ..estimate };
            let reference =
                Reference { header: Header { step: k, ..reference.header }, ..reference };
            approved = match gate.approve(active, slots.command.as_ref(), &estimate, &reference) {
                Ok(a) => a,
                Err((refusal, cause)) => {
                    let reason = cause.map_or(refusal.describe(), |e| {
                        format!("{}; fallback: {e}", refusal.describe())
                    });
                    sink.record(&event(k, period, refusal.event_kind(), active, &reason));
                    bail!("step {k}: aborted by the miss policy: {reason}");
                }
            };
            if let Some(refusal) = approved.refusal {
                summary.faults += 1;
                if refusal != sim::gate::Refusal::Missing {
                    sink.record(&event(
                        k,
                        period,
                        refusal.event_kind(),
                        active,
                        &refusal.describe(),
                    ));
                }
                sink.record(&event(
                    k,
                    period,
                    EventKind::Fallback,
                    instance::SUPERVISOR,
                    "fallback commands this step",
                ));
            }
            summary.steps = k + 1;
        }
        summary.wall_time_s = run_start.elapsed().as_secs_f64();
        Ok(())
    })?;
    stops.publish(&Stop {
        header: Header {
            step: steps,
            sim_time: steps as f64 * period,
            sender: instance::SUPERVISOR,
        },
        target: Stop::ALL,
    })?;
    children.join(Duration::from_secs(2));
    outcome?;
    summary.sim_time_s = steps as f64 * period;
    summary.real_time_factor = summary.sim_time_s / summary.wall_time_s.max(1e-9);
    summary.max_tilt_rad = metrics.max_tilt();
    summary.time_to_goal_s = metrics.time_to_goal();
    summary.peak_torque_nm = metrics.peak_torque();
    summary.rms_torque_nm = metrics.rms_torque();
    summary.metrics = metrics.criteria();
    let _ = started;
    Ok(summary)
}
