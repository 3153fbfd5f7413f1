//! Collecting one step: taking every sample waiting on the bus into the step's slots (and those
//! of later steps for later), judging each command, and waiting until the step is complete, its
//! deadline passes or the component it waits for has ended; the plant is waited for beyond the
//! deadline and restarted when it dies or hangs.

use super::recovery::after_deadline;
use super::{Ended, Supervisor};
use crate::cosim::slots::{StepSlots, Verdict, judge};
use crate::cosim::{GO_AHEAD, POLL, SLICE, TERMINATED};
use crate::role::Role;
use anyhow::{Result, bail};
use bus::samples::EventKind;
use bus::step_buffer::StepBuffer;
use bus::{Subscriber, Waiter, Wake, Wakeable};
use sim::InstanceId;
use sim::decision;
use sim::lockstep::SampleSink;
use std::time::{Duration, Instant};

impl<S: SampleSink> Supervisor<'_, S> {
    /// Collects step `k` until it is complete, its deadline passes, or the component it waits
    /// for has died. The plant's outputs are waited for beyond the deadline (a late plant is a
    /// miss), and a dead or hung plant is restarted and the step retried. Returns whether the
    /// plant missed the deadline.
    pub(super) fn collect_plant(
        &mut self,
        w: &mut Waiter<'_>,
        slots: &mut StepSlots,
    ) -> Result<bool> {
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
                let is_hung;
                (silent, is_hung) = after_deadline(silent, !slots.heard.plant);
                if !is_hung {
                    deadline += self.step_deadline;
                    continue;
                }
                let Some(exit) = self.procs.kill(InstanceId::PLANT) else {
                    bail!("step {k}: the plant process is gone");
                };
                Ended { exit, hung: true, noticed: Instant::now(), step: k }
            };
            self.restart(hung)?;
            // The new plant's silence is its own: it too gets HUNG_DEADLINES deadlines.
            silent = 0;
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
            // Nothing to wait for from a process that has ended, or from a controller the
            // steps go on without (the policy commands the step at once).
            if let Some(culprit) = slots.culprit()
                && (self.has_ended(culprit)
                    || (culprit == Role::Controller && self.without_controller()))
            {
                return Ok(());
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            // Commands wake it under `--realtime`: without a controller nothing would.
            let woken = self.options.realtime.is_some() && !self.without_controller();
            match w.wait(wait_slice(deadline - now, woken))? {
                Wake::Terminate => bail!("{TERMINATED} at step {}", slots.step),
                Wake::Timeout => self.poll_exits(),
                Wake::Notified => {}
            }
        }
    }

    /// Ends the run, with an event and a message, if the run's doorbell page was truncated
    /// (by another process: see `bus::page_guard`): no ring reaches anyone any more.
    pub(super) fn check_page(&mut self) -> Result<()> {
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
        // The commands of later steps stay where they are: a new one joins them, and only
        // those of the step (or stale) come out to be judged, in the order they arrived (the
        // plant may run up to GO_AHEAD steps ahead, so moving the kept ones out and back on
        // every drain cost an allocation and two copies of each, every time).
        let (procs, commands, mut forged) = (&self.procs, &mut early.commands, Vec::new());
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
        let controllers = &self.controllers;
        let mut active_heard = false;
        let due = self.early.commands.extract_if(.., |c| {
            let sender = c.header.sender;
            active_heard |= sender == active;
            !kept_for_later(c.header.step, k, controllers.is_known(sender))
        });
        let mut refused = Vec::new();
        for c in due {
            let sender = c.header.sender;
            match judge(&c, k, active, |id| controllers.is_known(id), slots.command.is_some()) {
                Verdict::Accept => slots.put_command(c, at),
                Verdict::Ignore => {}
                Verdict::Refuse(reason) => refused.push((sender, reason)),
            }
        }
        slots.heard.controller |= active_heard;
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
    pub(super) fn foreign_samples(&self) -> u64 {
        self.ports.guarded().iter().map(|s| s.refused()).sum()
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

/// How long collection sleeps at most, `left` before the deadline: [`SLICE`] where the commands
/// wake it (`--realtime`), [`POLL`] where it looks at the chain instead.
fn wait_slice(left: Duration, realtime: bool) -> Duration {
    left.min(if realtime { SLICE } else { POLL })
}

/// Whether a command for `step` of a `known` controller, come while step `k` is collected, is
/// kept for its own step: one of the [`GO_AHEAD`] steps the plant may run ahead.
fn kept_for_later(step: u64, k: u64, known: bool) -> bool {
    known && step > k && step - k <= GO_AHEAD
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collection_sleeps_a_slice_under_realtime_a_poll_otherwise_never_past_the_deadline() {
        let long = Duration::from_secs(1);
        assert_eq!(wait_slice(long, true), SLICE);
        assert_eq!(wait_slice(long, false), POLL);
        let short = Duration::from_micros(50);
        assert_eq!(wait_slice(short, true), short);
        assert_eq!(wait_slice(short, false), short);
        assert_eq!(wait_slice(Duration::ZERO, false), Duration::ZERO);
    }

    #[test]
    fn commands_of_the_steps_the_plant_may_run_ahead_are_kept_for_their_step() {
        assert!(kept_for_later(11, 10, true));
        assert!(kept_for_later(10 + GO_AHEAD, 10, true), "the last step of the window");
        assert!(!kept_for_later(11 + GO_AHEAD, 10, true), "past the window");
        assert!(!kept_for_later(10, 10, true), "the step itself is judged now");
        assert!(!kept_for_later(9, 10, true), "a late one too");
        assert!(!kept_for_later(11, 10, false), "an unknown sender's is judged (refused) now");
        assert!(kept_for_later(u64::MAX, u64::MAX - GO_AHEAD, true), "no overflow");
        assert!(!kept_for_later(u64::MAX, 0, true));
    }
}
