//! Processes that hung or ended: the silence that makes a component hung, the exits noticed,
//! the fate of each ended process (expected, a standby or a failed swap's, restarted, or
//! forgotten), and the restart, with the history of its inputs for a plant or an estimator and
//! the first step the supervisor must decide for a controller.

use super::{Ended, Supervisor, spawn_controller};
use crate::catch_up;
use crate::cosim::controllers::{Kind, Pending, Trial, Why};
use crate::cosim::slots::{CHAIN, Early, StepSlots};
use crate::cosim::{HUNG_DEADLINES, REPORT_GRACE};
use crate::role::Role;
use anyhow::Result;
use bus::cleanup_stale_nodes;
use bus::samples::{EventKind, Tick};
use sim::InstanceId;
use sim::decision;
use sim::lockstep::SampleSink;
use std::time::{Duration, Instant};

/// How long the plant's measurements must have stopped before a dead estimator's history is
/// complete (the plant stops a step after the estimator's last estimate).
const QUIET: Duration = Duration::from_millis(5);

impl<S: SampleSink> Supervisor<'_, S> {
    /// Counts deadlines a blamed component stayed completely silent; kills it when hung.
    pub(super) fn check_hung(&mut self, slots: &StepSlots) {
        let culprit = slots.culprit();
        for role in CHAIN[1..].iter().copied() {
            let id = self.instance_of(role);
            let blamed =
                culprit == Some(role) && self.procs.is_running(id) && !self.given_up_on(id);
            let (silent, hung) = after_deadline(self.silent[role], blamed && !slots.heard[role]);
            self.silent[role] = if hung { 0 } else { silent };
            if hung && let Some(exit) = self.procs.end_hung(id, REPORT_GRACE) {
                let step = self.current;
                self.ended.push(Ended { exit, hung: true, noticed: Instant::now(), step });
            }
        }
    }

    /// Notes every process that has exited since the last look (one `waitpid` per process:
    /// done when a wait times out, while waiting for processes, and every
    /// [`EXIT_CHECK_STEPS`](crate::cosim::EXIT_CHECK_STEPS) steps, not on every step).
    pub(super) fn poll_exits(&mut self) {
        let noticed = Instant::now();
        let exits = self.procs.exited();
        let step = self.current;
        self.ended.extend(exits.into_iter().map(|exit| Ended { exit, hung: false, noticed, step }));
    }

    /// Restarts (or forgets) every process that has ended.
    pub(super) fn handle_ended(&mut self) -> Result<()> {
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
        completed_ticks(&self.standby.ticks()[..done], &self.early)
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
        first_undecided(k, self.go_out, passed)
    }

    /// Logs the fault of an ended process and starts its replacement: the plant and the
    /// estimator with the history of their inputs, a controller as a new instance that takes
    /// over at the first step the plant cannot run on its own ([`Self::first_step_to_decide`]).
    pub(super) fn restart(&mut self, e: Ended) -> Result<()> {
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
                self.procs.spawn(role, InstanceId::PLANT, &[], Some(history))
            }
            Role::Estimator => {
                let history = self.estimator_history()?;
                self.procs.spawn(role, InstanceId::ESTIMATOR, &[], Some(history))
            }
            Role::Planner => self.procs.spawn(role, InstanceId::PLANNER, &[], None),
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

/// Consecutive completely silent deadlines of a component after one more deadline, `count`
/// before: one more if it was `silent` through it, none once it was heard; and whether that
/// many make it hung ([`HUNG_DEADLINES`]).
pub(super) fn after_deadline(count: u32, silent: bool) -> (u32, bool) {
    let count = if silent { count.saturating_add(1) } else { 0 };
    (count, count >= HUNG_DEADLINES)
}

/// The first step after `k` whose actuation the supervisor decides, the newest `Go` out being
/// `go_out`'s: the plant runs a step on its own only when its undecided `Go` is out and the
/// command of the step before `passed` the gate's check.
fn first_undecided(k: u64, go_out: Option<u64>, passed: impl Fn(u64) -> bool) -> u64 {
    let mut step = k + 1;
    while go_out.is_some_and(|out| step <= out) && passed(step - 1) {
        step += 1;
    }
    step
}

/// The ticks of the steps a plant completed: the `decided` steps' (their measurements in), then
/// those of the steps it ran ahead on its own, in order, as long as each one's tick, truth and
/// measurement are in `early`.
fn completed_ticks(decided: &[Tick], early: &Early) -> Vec<Tick> {
    let mut ticks = decided.to_vec();
    while let Some(t) = early.ticks.get(ticks.len() as u64) {
        let step = t.header.step;
        if !(early.measurements.has(step) && early.truths.has(step)) {
            break;
        }
        ticks.push(*t);
    }
    ticks
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::samples::{Header, Measurement, PlantTruth};

    #[test]
    fn a_component_is_hung_after_hung_deadlines_silent_deadlines_in_a_row() {
        let mut count = 0;
        for _ in 1..HUNG_DEADLINES {
            let hung;
            (count, hung) = after_deadline(count, true);
            assert!(!hung, "{count} silent deadlines");
        }
        assert_eq!(after_deadline(count, true), (HUNG_DEADLINES, true));
        assert_eq!(after_deadline(count, false), (0, false), "heard once: the count starts over");
        assert_eq!(after_deadline(0, false), (0, false));
        assert_eq!(after_deadline(u32::MAX, true), (u32::MAX, true), "no overflow");
    }

    #[test]
    fn the_supervisor_decides_the_first_step_the_plant_cannot_run_on_its_own() {
        let all = |_| true;
        assert_eq!(first_undecided(10, None, all), 11, "no go-ahead out");
        assert_eq!(first_undecided(10, Some(10), all), 11, "only the step's own");
        assert_eq!(first_undecided(10, Some(13), all), 14, "every go-ahead out runs");
        assert_eq!(first_undecided(10, Some(13), |s| s != 12), 13, "step 12's command failed");
        assert_eq!(first_undecided(10, Some(13), |s| s != 10), 11, "step 10's command failed");
        assert_eq!(first_undecided(10, Some(5), all), 11, "an old go-ahead");
    }

    fn header(step: u64) -> Header {
        Header { step, ..Header::default() }
    }

    fn tick(step: u64) -> Tick {
        Tick { header: header(step), ..Tick::default() }
    }

    #[test]
    fn a_plants_history_runs_to_the_last_step_it_completed_without_a_gap() {
        let decided = [tick(0), tick(1)];
        let mut early = Early::default();
        assert_eq!(completed_ticks(&decided, &early), decided, "nothing run ahead");
        for step in [2, 3, 5] {
            early.ticks.push(tick(step), None);
            early.truths.push(PlantTruth { header: header(step), ..Default::default() }, None);
        }
        for step in [2, 5] {
            let m = Measurement { header: header(step), ..Default::default() };
            early.measurements.push(m, None);
        }
        let steps: Vec<u64> =
            completed_ticks(&decided, &early).iter().map(|t| t.header.step).collect();
        assert_eq!(steps, [0, 1, 2], "step 3 has no measurement: 5 is not reached");
        early.measurements.push(Measurement { header: header(3), ..Default::default() }, None);
        let steps: Vec<u64> =
            completed_ticks(&decided, &early).iter().map(|t| t.header.step).collect();
        assert_eq!(steps, [0, 1, 2, 3], "no tick of step 4");
    }
}
