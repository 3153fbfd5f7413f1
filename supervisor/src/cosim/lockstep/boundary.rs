//! The step boundary, before a decided [`Go`](bus::samples::Go): scripted swaps' processes
//! started ahead of time, every process the next step needs waited for (simulated time stands
//! still meanwhile), and the switch of the active controller when a swap is due.

use super::{Supervisor, spawn_controller};
use crate::cosim::TERMINATED;
use crate::cosim::controllers::{Kind, Pending, Why};
use crate::role::Role;
use anyhow::{Result, bail};
use bus::samples::EventKind;
use bus::{Waiter, Wake};
use sim::InstanceId;
use sim::decision;
use sim::lockstep::SampleSink;
use std::time::{Duration, Instant};

impl<S: SampleSink> Supervisor<'_, S> {
    /// Before the decided `Go` of step `k`: starts scripted swaps' processes ahead of time, waits
    /// for every process the step needs, and switches the active controller when a swap is due.
    pub(super) fn boundary(&mut self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
        self.start_scheduled(k)?;
        self.await_ready(w, k)?;
        self.expire_requests(k)?;
        let procs = &self.procs;
        if let Some((old, next)) = self.controllers.activate(k, |id| procs.is_ready(id)) {
            let why = why_switched(&next.why, k, Instant::now());
            let text = decision::swap(old, next.instance, &why, &next.kind.describe());
            self.emit(k, EventKind::Swap, next.instance, &text)?;
        }
        Ok(())
    }

    /// Starts the process of the next scripted swap when its step is about
    /// [`SPAWN_AHEAD`](crate::cosim::SPAWN_AHEAD) of wall time after step `k`.
    pub(super) fn start_scheduled(&mut self, k: u64) -> Result<()> {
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

    /// Processes that must be ready before the `Go` of `step`: restarted components, the
    /// controllers due by that step, and at start-up everyone.
    pub(super) fn unready(&self, step: u64) -> impl Iterator<Item = InstanceId> + '_ {
        [InstanceId::PLANT, InstanceId::ESTIMATOR, InstanceId::PLANNER]
            .into_iter()
            .chain(std::iter::once(self.controllers.active()))
            .chain(self.controllers.due_by(step))
            .filter(|id| self.procs.is_running(*id) && !self.procs.is_ready(*id))
            .filter(|id| !self.given_up_on(*id))
    }

    /// Whether the steps go on without `id`, a restarted active controller not ready within
    /// the start-up deadline that has still not joined.
    pub(super) fn given_up_on(&self, id: InstanceId) -> bool {
        self.unawaited == Some(id) && !self.procs.is_ready(id)
    }

    /// Whether the steps go on without a controller (see [`Self::given_up_on`]).
    pub(super) fn without_controller(&self) -> bool {
        self.unawaited.is_some_and(|id| !self.procs.is_ready(id))
    }

    /// Waits (simulated time standing still) until [`Self::unready`] is empty, restarting what
    /// dies meanwhile; fails when a process is not ready within the start-up deadline.
    pub(super) fn await_ready(&mut self, w: &mut Waiter<'_>, step: u64) -> Result<()> {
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
            let restarted =
                |id| self.controllers.pending(id).is_some_and(|p| matches!(p.why, Why::Restart));
            if let Some(late) = late
                && self.running
                && restarted(late)
            {
                self.unawaited = Some(late);
                let text = format!(
                    "controller {late} not ready within {:?} (timing.startup_deadline_ms): the \
                     steps go on under the timing policy until it joins",
                    self.startup_deadline
                );
                self.emit(self.current, EventKind::Info, late, &text)?;
                eprintln!("warning: {text}");
                continue;
            }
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
}

/// What the `Swap` event of a switch at step `k` (at `now`) says of why, after the instances:
/// nothing for a scripted swap; for a requested one, the step it was asked at and the steps and
/// wall time since; for a restart, that it replaces a failed instance.
fn why_switched(why: &Why, k: u64, now: Instant) -> String {
    match *why {
        Why::Scheduled => String::new(),
        Why::Requested { step, at, .. } => format!(
            ", requested at step {step}: {} steps, {:.1} ms later",
            k.saturating_sub(step),
            now.saturating_duration_since(at).as_secs_f64() * 1e3
        ),
        Why::Restart => decision::REPLACING_FAILED.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_switch_says_why_a_requested_one_how_long_after_the_request() {
        let at = Instant::now();
        let now = at + Duration::from_micros(2_460);
        let requested = Why::Requested { by: InstanceId(7), step: 120, at };
        assert_eq!(
            why_switched(&requested, 123, now),
            ", requested at step 120: 3 steps, 2.5 ms later"
        );
        assert_eq!(why_switched(&Why::Scheduled, 123, now), "");
        assert_eq!(why_switched(&Why::Restart, 123, now), decision::REPLACING_FAILED);
        let late = Why::Requested { by: InstanceId(7), step: 124, at: now };
        assert_eq!(why_switched(&late, 123, at), ", requested at step 124: 0 steps, 0.0 ms later");
    }
}
