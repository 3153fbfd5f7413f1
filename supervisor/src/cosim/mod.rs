//! The multi-process co-simulation: the supervisor launches one process per component, drives
//! the lockstep over iceoryx2, enforces every step's deadline, swaps controllers and survives
//! component crashes (see `docs/architecture.md`).
//!
//! # A step
//!
//! Step `k`: the plant runs once it has the [`Go`](bus::samples::Go) of `k` and, unless that
//! `Go` is decided, the command of `k - 1` passing the gate's check ([`sim::arbiter`]); it
//! publishes the [`Tick`](bus::samples::Tick) (what it applies, who answers `k`), truth and
//! measurement; the estimator and the controller follow. The supervisor is beside the chain,
//! on another core: as it begins to collect step `k` it publishes undecided `Go`s up to
//! [`GO_AHEAD`] steps ahead for the steps whose boundary has nothing to do; it waits on events
//! and control requests (one doorbell, [`bus::bells`]) and looks at the chain every [`POLL`]
//! (under `--realtime` the commands wake it too) until the samples of `k` are in (the command
//! is the last to come) or the deadline `timing.step_deadline_ms` passes; it logs the samples
//! in lockstep order and runs [`sim::gate::Gate`] (its fallback controller lives here, so it
//! cannot die with the components). A missing or refused command, a boundary with work to do
//! or pacing make it publish a decided `Go` of `k + 1` after the decision.
//!
//! The processes of the chain run on one core ([`crate::affinity`]): the chain has one process
//! working at a time, and a hand-over on one core is a plain context switch, where across
//! cores it wakes an idle core. The lockstep thread runs on another, and the planner runs ahead
//! (see `ballbot node` (the `cli` crate)).
//!
//! # Faults
//!
//! - **Missed deadline** (slow or hung component): counted, logged as a `DeadlineMiss` event,
//!   and the policy decides the step (`fallback`: the gate's fallback controller commands it;
//!   `hold`: the last command again; `abort`: the run ends with an error). The fallback needs
//!   the step's estimate and reference: when they are missing the supervisor's standby
//!   (`standby`) supplies them, bit-identical to what the processes would have sent, logged
//!   with the supervisor as sender. A component that sends nothing at all for
//!   [`HUNG_DEADLINES`] deadlines in a row is hung: it is killed and restarted, as if it had
//!   crashed. Without the plant's outputs no step can go on: a late plant is waited for (still
//!   counted), a dead or hung one is restarted and the step retried.
//! - **Crash** (SIGKILL, error exit): noticed within one deadline (the supervisor checks its
//!   children whenever nothing arrived for [`SLICE`]); the step is decided as for a miss; the
//!   process is restarted before the next step, at most `timing.max_restarts` times per role,
//!   then the run ends with an error naming the role. Simulated time stands still while a
//!   process restarts (lockstep), so the fallback commands exactly the step of the crash; with
//!   `--realtime` the pacing resumes after the pause. A restarted plant or estimator gets the
//!   history of its inputs (`catch_up`) and resumes in the state its predecessor died in; a
//!   restarted planner replans; a crashed controller is replaced by a new instance of the same
//!   law that takes over from the current estimate, exactly like a swap.
//! - **Bad command** (NaN, infinite, over the torque limit): refused by the gate, counted, and
//!   the policy decides the step. A command from an instance that is not a controller of the
//!   run (a foreign process), or not the active one, is refused and logged as an event.
//!
//! # Hot swap
//!
//! A new controller process gets a new instance id ([`sim::InstanceId::controller`]); it idles
//! until the supervisor makes it the active instance in a `Go` (the plant's tick says so), then
//! takes over from that step's estimate (`ballbot node` (the `cli` crate)); the old one is stopped with a
//! targeted `Stop` after that step.
//! Scripted swaps (`[[events]]`) switch at the step [`sim::lockstep::swap_schedule`] gives, as
//! in the in-process runner (bit-identical samples); their process is started about
//! [`SPAWN_AHEAD`] of wall time earlier, and the lockstep waits for it if it is not ready by
//! then. A swap requested over the `control` topic (`ballbot swap <run-id> --controller <law>`)
//! switches at the first step boundary after the new process is ready. Every switch is a
//! `Swap` event.

mod controllers;
mod fault_echo;
mod identity;
mod lockstep;
mod procs;
mod slots;
mod standby;

use crate::affinity::Pinned;
use anyhow::{Context, Result, bail};
use bus::{Bus, RunId, SUPERVISOR_ROLE, Trust, Wakeable, cleanup_stale_nodes, with_waiter};
use lockstep::{Ports, Supervisor};
use procs::{Launcher, Procs};
use sim::Scenario;
use sim::lockstep::SampleSink;
use sim::metrics::{Outcome, Summary};
use sim::reference::ReferenceSource;
use sim::stages::PlannerStage;
use sim::startup::Startup;
use std::path::Path;
use std::time::{Duration, Instant};

pub use slots::{Verdict, judge};

/// Consecutive deadlines a component may stay completely silent before it counts as hung.
pub const HUNG_DEADLINES: u32 = 3;

/// How often the supervisor checks its children while it waits and nothing arrives, when the
/// commands wake it (with `--realtime`, where every step waits for its decided `Go`).
pub const SLICE: Duration = Duration::from_millis(10);

/// How often the supervisor looks at the chain when the commands do not wake it (as fast as
/// possible, the plant runs ahead on undecided go-aheads and nothing in the chain waits for the
/// supervisor, so no process of the chain pays for waking it on the other core).
pub const POLL: Duration = Duration::from_micros(200);

/// Steps the plant may run ahead of the supervisor's decisions: undecided go-aheads are
/// published up to this many steps ahead, refilled when half of them are used, so that a
/// supervisor held up on its core for a while does not hold up the chain.
pub const GO_AHEAD: u64 = 64;

/// Steps between checks for processes that exited while nothing waited for them.
pub const EXIT_CHECK_STEPS: u64 = 64;

/// How long a component that reported its failure may take to exit by itself (and print why,
/// a Python traceback) before it is killed.
pub const REPORT_GRACE: Duration = Duration::from_millis(300);

/// Wall time ahead of a scripted swap at which its process is started.
pub const SPAWN_AHEAD: Duration = Duration::from_millis(300);

/// How a multi-process run is driven.
#[derive(Clone, Debug, Default)]
pub struct CoSimOptions {
    /// Pace steps to the wall clock at this factor (1.0 = real time); as fast as possible when
    /// absent.
    pub realtime: Option<f64>,
    /// Use this run id instead of a generated one.
    pub run_id: Option<String>,
}

/// The CPU of the chain's processes: another than the lockstep thread's, so that the
/// supervisor decides beside the chain; under `--realtime` the same, because there every step
/// waits for the supervisor's decided `Go`, and waking the chain's core from idle across cores
/// each step costs more than the step.
fn chain_cpu(pinned: &Pinned, options: &CoSimOptions) -> usize {
    match options.realtime {
        Some(_) => pinned.cpu(),
        None => pinned.original().other_than(pinned.cpu()).unwrap_or(pinned.cpu()),
    }
}

/// Refuses a run id that a live run already has (`ps` and `swap` would reach only one of the
/// two). Checked once this supervisor's node exists, so that of two supervisors starting with
/// the same id at once, each sees the other.
fn refuse_live_run(run: &RunId) -> Result<()> {
    let own = std::process::id();
    let other = bus::members(run)?
        .into_iter()
        .find(|m| m.alive && m.role == SUPERVISOR_ROLE && m.pid != own);
    match other {
        Some(m) => bail!(
            "run id `{run}` is taken by a live run (supervisor pid {}): choose another --run-id, \
             or stop that run first",
            m.pid
        ),
        None => Ok(()),
    }
}

/// Runs a scenario as separate processes, sending every sample to `sink`. `scenario` is the
/// loaded file with the command line's overrides (the controller law is passed to the processes;
/// the duration matters only here); `source` is its planned reference (the supervisor's goal
/// and standby reference, handed to the planner process: `sim::plan_handover`).
pub fn run_multi_process<S: SampleSink>(
    scenario_path: &Path,
    scenario: &Scenario,
    source: ReferenceSource,
    sink: &mut S,
    options: &CoSimOptions,
) -> Result<Summary> {
    let entered = Instant::now();
    cleanup_stale_nodes().context("cleaning up what earlier runs left in shared memory")?;
    let run = match &options.run_id {
        Some(id) => RunId::new(id)?,
        None => RunId::generate(),
    };
    let trust = Trust::new(&run, std::process::id());
    let bus =
        Bus::open(&run, SUPERVISOR_ROLE, sim::InstanceId::SUPERVISOR)?.trusting(trust.clone());
    refuse_live_run(&run)?;
    let ports = Ports::open(&bus)?;
    eprintln!("run id {run} (swap its controller with `ballbot swap {run} --controller <law>`)");
    let pinned = Pinned::here();
    let launcher = Launcher {
        exe: std::env::current_exe().context("locating the ballbot executable")?,
        scenario: scenario_path.to_path_buf(),
        run,
        chain_cpu: pinned.as_ref().map(|p| (chain_cpu(p, options), p.original())),
        plan: sim::plan_handover::encode(&source, scenario),
    };
    let mut procs = Procs::new(launcher, scenario.timing.max_restarts);
    Supervisor::<S>::spawn_initial(&mut procs, scenario)?;
    let spawned = Instant::now();
    let planner = PlannerStage::with_source(source, scenario)?;
    let mut supervisor = Supervisor::new(scenario, options, &ports, procs, planner, sink, trust)?;
    let mut sources: Vec<&dyn Wakeable> = vec![&ports.events, &ports.control, &ports.joins];
    if options.realtime.is_some() {
        sources.push(&ports.commands);
    }
    let outcome = with_waiter(&sources, |waiter| supervisor.run(waiter))?;
    supervisor.stop_all();
    supervisor.tell_fault_counts();
    let startup =
        supervisor.first_step().map(|first| Startup::of_runner(entered, spawned, first).report());
    outcome.map(|summary| Summary { startup, ..summary }).map_err(|error| {
        let mut summary = supervisor.summary();
        summary.startup = startup;
        let interrupted = error.to_string().starts_with(TERMINATED);
        summary.outcome = if interrupted { Outcome::Interrupted } else { Outcome::Aborted };
        summary.reason = Some(format!("{error:#}"));
        anyhow::Error::new(RunEnded { summary, error })
    })
}

/// The start of the error of a run that SIGINT or SIGTERM ended.
pub const TERMINATED: &str = "terminated (SIGINT/SIGTERM)";

/// A run that ended before its last step: why, and the summary of the steps it ran (its
/// `outcome` `aborted` or `interrupted`, its `reason` the error's text), for `summary.json`.
#[derive(Debug)]
pub struct RunEnded {
    /// The summary of the steps run.
    pub summary: Summary,
    /// Why the run ended.
    pub error: anyhow::Error,
}

impl std::fmt::Display for RunEnded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for RunEnded {}
