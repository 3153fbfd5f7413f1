//! The in-process runner: every component in one process, the same stages and the same lockstep
//! schedule as the co-simulation (`docs/architecture.md`), so that both give bit-identical
//! samples.

use crate::decision;
use crate::faults::{self, FaultRole};
use crate::gate::{Approved, Gate};
use crate::metrics::{MetricsAccumulator, Outcome, Summary};
use crate::reference::ReferenceSource;
use crate::scenario::{ControllerSpec, Scenario, ScheduledSwap};
use crate::stages::{
    ControllerStage, EstimatorStage, HostedController, PlannerStage, PlantStage, StageError,
};
use crate::startup::Startup;
use samples::Sample;
use samples::{Command, Estimate, Event, EventKind, Header, InstanceId, Reference, Tick};
use std::time::Instant;

/// Receives every sample of a run, in lockstep order.
pub trait SampleSink {
    /// Called once per sample.
    fn record<T: Sample>(&mut self, sample: &T);

    /// Whether the run is to end now (SIGINT or SIGTERM at the terminal), asked every
    /// [`INTERRUPT_CHECK_STEPS`] steps; never, by default.
    fn interrupted(&self) -> bool {
        false
    }
}

/// How often the in-process runner asks its sink whether the run is interrupted (every 1,024
/// steps: about 5 ms of a run at its usual speed, 1 s of simulated time at 1 kHz).
pub const INTERRUPT_CHECK_STEPS: u64 = 1024;

/// A sink that drops everything (benchmarks, sweeps).
pub struct Discard;

impl SampleSink for Discard {
    fn record<T: Sample>(&mut self, _sample: &T) {}
}

/// A run could not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A stage failed.
    #[error("step {step}: {source}")]
    Stage {
        /// The step.
        step: u64,
        /// The failure.
        source: StageError,
    },
    /// The scenario has an external controller, which only a multi-process run can start.
    #[error(
        "the scenario's controller `{0}` is an external process: run it without --in-process \
         (the in-process runner hosts the built-in laws only)"
    )]
    ExternalController(String),
    /// The scenario's plant is an FMU, which only the plant process loads.
    #[error(
        "the scenario's plant is the FMU {0}: run it without --in-process (the FMU runs in the \
         plant process)"
    )]
    FmuPlant(String),
    /// The scenario injects a fault that only processes can have.
    #[error(
        "the scenario's fault {0} concerns processes (another role than the controller, or a \
         slow start): run it without --in-process"
    )]
    ProcessFault(String),
    /// The run ended before its last step: why, and the summary of the steps it ran
    /// (`outcome` aborted, `reason` the error's text).
    #[error("{source}")]
    Ended {
        /// The summary of the steps run.
        summary: Box<Summary>,
        /// Why the run ended.
        #[source]
        source: Box<RunError>,
    },
    /// SIGINT or SIGTERM ended the run ([`SampleSink::interrupted`]).
    #[error("step {step}: interrupted (SIGINT/SIGTERM)")]
    Interrupted {
        /// The first step not run.
        step: u64,
    },
    /// The miss policy is abort and a command was refused.
    #[error("step {step}: aborted: {reason}")]
    Aborted {
        /// The step.
        step: u64,
        /// Why.
        reason: String,
    },
}

/// Tolerance on the ball's distance to the goal for `time_to_goal_s` \[m\].
pub const GOAL_TOLERANCE: f64 = 0.05;

/// The plant's tick of step `k`: the actuation approved for step `k - 1` and who answers `k`.
pub fn tick(step: u64, period: f64, approved: &Approved, active: InstanceId) -> Tick {
    Tick {
        header: Header { step, sim_time: step as f64 * period, sender: InstanceId::PLANT },
        tau_v: approved.tau_v,
        source: approved.source,
        active_controller: active,
    }
}

/// An event sample from the supervisor.
pub fn event(step: u64, period: f64, kind: EventKind, subject: InstanceId, text: &str) -> Event {
    let h = Header { step, sim_time: step as f64 * period, sender: InstanceId::SUPERVISOR };
    Event::new(h, kind, subject, text)
}

/// The steps at which the scheduled swaps take effect, in order: swap `i` at the first step whose
/// time reaches its `at`, and never in the same step as the swap before it; swaps that would
/// fall on or after the last step (`steps`, which has no command) are dropped. Both runners
/// switch exactly here.
pub fn swap_schedule(
    swaps: &[ScheduledSwap],
    period: f64,
    steps: u64,
) -> Vec<(u64, ControllerSpec)> {
    let reached = |at: f64, k: u64| at <= k as f64 * period + 1e-12;
    let mut sorted = swaps.to_vec();
    sorted.sort_by(|a, b| a.at.total_cmp(&b.at));
    let mut schedule = Vec::with_capacity(sorted.len());
    let mut earliest = 0;
    for swap in sorted {
        let mut k = ((swap.at / period).floor().max(0.0) as u64).max(earliest);
        while k > earliest && reached(swap.at, k - 1) {
            k -= 1;
        }
        while !reached(swap.at, k) {
            k += 1;
        }
        if k >= steps {
            break;
        }
        schedule.push((k, swap.spec()));
        earliest = k + 1;
    }
    schedule
}

/// Runs a scenario in one process, sending every sample to `sink`.
pub fn run_in_process<S: SampleSink>(
    scenario: &Scenario,
    sink: &mut S,
) -> Result<Summary, RunError> {
    let source =
        ReferenceSource::plan(scenario).map_err(|source| RunError::Stage { step: 0, source })?;
    run_in_process_with(scenario, source, sink)
}

/// Runs a scenario in one process on an already planned reference. The summary's wall time
/// covers the lockstep only, as in the multi-process run.
pub fn run_in_process_with<S: SampleSink>(
    scenario: &Scenario,
    source: ReferenceSource,
    sink: &mut S,
) -> Result<Summary, RunError> {
    if let Some(command) = scenario.external_controller() {
        return Err(RunError::ExternalController(command));
    }
    run_hosting(scenario, source, None, sink)
}

/// A controller of the run's own, not a built-in law: the instance that commands from step 0
/// in place of the scenario's `[controller]`, and how the summary names it.
pub struct Hosted<'c> {
    /// The controller (instance [`InstanceId::FIRST_CONTROLLER`]).
    pub controller: Box<dyn HostedController + 'c>,
    /// The summary's `controller`.
    pub describe: String,
}

/// Runs a scenario in one process as [`run_in_process_with`] does, with `hosted` (when given)
/// as the first controller instead of the scenario's. Scheduled swaps to built-in laws happen as
/// scheduled; a failed step of `hosted` ends the run with its error (there is nothing to
/// restart it from).
pub fn run_hosting<S: SampleSink>(
    scenario: &Scenario,
    source: ReferenceSource,
    hosted: Option<Hosted<'_>>,
    sink: &mut S,
) -> Result<Summary, RunError> {
    let entered = Instant::now();
    let external_swap = scenario.events.iter().map(ScheduledSwap::spec).find(|s| s.law().is_none());
    if let Some(spec) = external_swap {
        return Err(RunError::ExternalController(spec.describe()));
    }
    if let Some(fmu) = &scenario.plant.fmu {
        return Err(RunError::FmuPlant(fmu.path.display().to_string()));
    }
    if let Some(fault) = scenario.faults.iter().find(|f| f.needs_processes()) {
        return Err(RunError::ProcessFault(format!("{fault:?}")));
    }
    let period = scenario.control_period_s;
    let at = |step| move |source| RunError::Stage { step, source };
    let mut plant = PlantStage::new(scenario).map_err(at(0))?;
    let mut estimator = EstimatorStage::new(scenario).map_err(at(0))?;
    let mut planner = PlannerStage::with_source(source, scenario).map_err(at(0))?;
    let mut gate = Gate::new(scenario).map_err(at(0))?;
    let mut controllers_started = 0;
    // The law that restarts a failed controller: none for a hosted one.
    let mut law = hosted.is_none().then_some(scenario.controller.config.law);
    let mut summary = Summary { scenario: scenario.name.clone(), ..Summary::default() };
    let mut controller: Box<dyn HostedController + '_> = match hosted {
        Some(hosted) => {
            summary.controller = hosted.describe;
            hosted.controller
        }
        None => {
            summary.controller = scenario.controller.first().describe();
            let first = InstanceId::FIRST_CONTROLLER;
            Box::new(
                ControllerStage::new(scenario, scenario.controller.config.law, first)
                    .map_err(at(0))?,
            )
        }
    };
    let steps = scenario.steps();
    let mut swaps = swap_schedule(&scenario.events, period, steps)
        .into_iter()
        .filter_map(|(k, spec)| Some((k, spec.law()?)))
        .peekable();
    let deadline_ms = scenario.timing.step_deadline_ms;
    // Within MAX_MS in a validated scenario, so always a duration.
    let wall_deadline = scenario
        .timing
        .in_process_wall_deadline
        .then(|| crate::scenario::ms_duration(deadline_ms).ok())
        .flatten();
    let (max_restarts, mut restarts) = (scenario.timing.max_restarts, 0);
    // The step at which the replacement of a failed controller takes over.
    let mut replacement_due = None;
    let mut metrics =
        MetricsAccumulator::of_scenario(scenario, planner.source().goal(), GOAL_TOLERANCE);
    let mut approved = Approved { tau_v: [0.0; 3], source: InstanceId::SUPERVISOR, refusal: None };
    let start = Instant::now();
    summary.startup = Some(Startup::of_runner(entered, start, start).report());
    // The steps, as a closure: a run that ends early still has the summary of what it ran.
    let mut lockstep = || -> Result<(), RunError> {
        for k in 0..=steps {
            if k % INTERRUPT_CHECK_STEPS == 0 && k > 0 && sink.interrupted() {
                return Err(RunError::Interrupted { step: k });
            }
            // The tick names the instance that answers the step: after a swap or a restart, the
            // new one (a restart first, as the supervisor switches at most once per step).
            let switch = if let Some(law) = law.filter(|_| replacement_due == Some(k)) {
                replacement_due = None;
                Some((law, decision::REPLACING_FAILED))
            } else {
                swaps.next_if(|(step, _)| *step == k).map(|(_, next)| (next, ""))
            };
            let active = match switch {
                Some(_) => InstanceId::controller(controllers_started + 1),
                None => controller.instance(),
            };
            let t = tick(k, period, &approved, active);
            sink.record(&t);
            let (measurement, truth) = plant.on_tick(&t).map_err(at(k))?;
            sink.record(&measurement);
            sink.record(&truth);
            let estimate: Estimate = estimator.on_measurement(&measurement).map_err(at(k))?;
            sink.record(&estimate);
            let reference: Reference = planner.on_tick(&t);
            for timing in planner.take_timings() {
                sink.record(&timing);
            }
            sink.record(&reference);
            metrics.add(&truth, &reference);
            if k == steps {
                break;
            }
            if let Some((next_law, why)) = switch {
                controllers_started += 1;
                let mut next = ControllerStage::new(scenario, next_law, active).map_err(at(k))?;
                next.take_over(&estimate, &reference, &approved.tau_v).map_err(at(k))?;
                let text = decision::swap(controller.instance(), active, why, next_law.name());
                sink.record(&event(k, period, EventKind::Swap, active, &text));
                (controller, law) = (Box::new(next), Some(next_law));
            }
            // The controller's step, as its process would take it: a step past the deadline is
            // not waited for, a failed one ends the instance. Past the deadline means the injected
            // delays exceed it, or, when asked for, the wall time the step took.
            let asked = Instant::now();
            if wall_deadline.is_some() {
                faults::slow_down(&scenario.faults, FaultRole::Controller, k);
            }
            let result = faults::controller_step(
                controller.as_mut(),
                &scenario.faults,
                k,
                &estimate,
                &reference,
                &approved.tau_v,
            );
            let late = match wall_deadline {
                Some(deadline) => asked.elapsed() > deadline,
                None => faults::delay_ms(&scenario.faults, FaultRole::Controller, k) > deadline_ms,
            };
            let mut failed = None;
            let command: Option<Command> = match result {
                Ok(c) if !late => {
                    sink.record(&c);
                    Some(c)
                }
                Ok(_) => None,
                Err(e) => {
                    let text = samples::failure_text("controller", active, k, &e);
                    let h = Header { step: k, sim_time: k as f64 * period, sender: active };
                    sink.record(&Event::new(h, EventKind::ComponentFault, active, &text));
                    if law.is_none() {
                        return Err(RunError::Stage { step: k, source: e });
                    }
                    failed = Some(text);
                    None
                }
            };
            if command.is_none() {
                summary.deadline_misses += 1;
                let text = decision::deadline_miss(k, &["command"], "controller");
                sink.record(&event(k, period, EventKind::DeadlineMiss, active, &text));
            }
            let decided =
                decision::decide(&mut gate, active, command.as_ref(), &estimate, &reference)
                    .map_err(|(_, reason)| RunError::Aborted { step: k, reason })?;
            for note in &decided.notes {
                sink.record(&event(k, period, note.kind, note.subject, &note.text));
            }
            summary.faults += u64::from(decided.is_fault());
            approved = decided.approved;
            if let Some(last) = failed {
                restarts += 1;
                if restarts > max_restarts {
                    return Err(RunError::Aborted {
                        step: k,
                        reason: format!(
                            "the controller failed {restarts} times, more than \
                         timing.max_restarts = {max_restarts}; the last time: {last}"
                        ),
                    });
                }
                summary.faults += 1;
                let text = decision::component_fault(
                    "controller",
                    active,
                    decision::FAILED_STEP,
                    k,
                    restarts,
                    max_restarts,
                );
                sink.record(&event(k, period, EventKind::ComponentFault, active, &text));
                replacement_due = Some(k + 1);
            }
            summary.steps = k + 1;
        }
        Ok(())
    };
    let ended = lockstep();
    summary.sim_time_s = summary.steps as f64 * period;
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.real_time_factor = summary.sim_time_s / summary.wall_time_s.max(1e-9);
    summary.max_tilt_rad = metrics.max_tilt();
    summary.time_to_goal_s = metrics.time_to_goal();
    summary.reached_goal_s = metrics.reached_goal();
    summary.peak_torque_nm = metrics.peak_torque();
    summary.rms_torque_nm = metrics.rms_torque();
    summary.min_clearance_m = metrics.min_clearance();
    summary.metrics = metrics.criteria();
    match ended {
        Ok(()) => Ok(summary),
        Err(source) => {
            summary.outcome = match source {
                RunError::Interrupted { .. } => Outcome::Interrupted,
                _ => Outcome::Aborted,
            };
            summary.reason = Some(source.to_string());
            Err(RunError::Ended { summary: Box::new(summary), source: Box::new(source) })
        }
    }
}
