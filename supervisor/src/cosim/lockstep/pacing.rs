//! When the plant may run on and when a step is due: the [`Go`]s the supervisor publishes
//! (decided, or undecided up to [`GO_AHEAD`] steps ahead so that the plant runs beside the
//! supervisor), and the wall clock under `--realtime` (and the steps that take about
//! [`SPAWN_AHEAD`] at the run's pace).

use super::Supervisor;
use crate::cosim::{GO_AHEAD, SLICE, SPAWN_AHEAD, TERMINATED};
use anyhow::{Result, bail};
use bus::samples::Go;
use bus::{Waiter, Wake};
use sim::InstanceId;
use sim::gate::Approved;
use sim::lockstep::SampleSink;
use std::time::{Duration, Instant};

impl<S: SampleSink> Supervisor<'_, S> {
    /// Publishes the [`Go`] of `step`: with the supervisor's decision, or, without, leaving
    /// the step's actuation to the plant ([`sim::arbiter`]).
    pub(super) fn publish_go(&mut self, step: u64, decided: Option<Approved>) -> Result<()> {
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
    pub(super) fn go_ahead(&mut self) -> Result<()> {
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

    /// Steps that take about [`SPAWN_AHEAD`] of wall time at the current pace.
    pub(super) fn steps_ahead(&self, k: u64) -> u64 {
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
    pub(super) fn pace(&self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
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
}
