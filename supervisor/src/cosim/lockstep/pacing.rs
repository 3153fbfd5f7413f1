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
    /// every step up to [`go_ahead_until`] whose boundary has nothing to do. The supervisor then
    /// decides each step beside the chain instead of in it.
    pub(super) fn go_ahead(&mut self) -> Result<()> {
        let Some(mut out) = self.go_out else { return Ok(()) };
        let last = go_ahead_until(out, self.current, self.steps);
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
        let running = self.run_start.elapsed().saturating_sub(self.paused);
        steps_in_spawn_ahead(k, running, self.options.realtime, self.period)
    }

    /// With `--realtime`, sleeps until step `k` is due (never, for a time past any `Instant`),
    /// in slices of at most [`SLICE`], so that SIGINT and SIGTERM end the run at once.
    pub(super) fn pace(&self, w: &mut Waiter<'_>, k: u64) -> Result<()> {
        let Some(factor) = self.options.realtime else { return Ok(()) };
        let due = due_after(k, self.period, factor).and_then(|a| self.pacing_origin.checked_add(a));
        while let Some(wait) = wait_for(due, Instant::now()) {
            if w.wait(wait)? == Wake::Terminate {
                bail!("{TERMINATED} at step {k}, waiting for its time (--realtime)");
            }
        }
        Ok(())
    }
}

/// The last step whose undecided `Go` may be out once step `k` of a run of `steps` is being
/// collected and the newest `Go` out is `out`'s: up to [`GO_AHEAD`] steps after `k` (never past
/// the run's last step), refilled only when half of them are used (`out` otherwise).
fn go_ahead_until(out: u64, k: u64, steps: u64) -> u64 {
    if out >= k.saturating_add(GO_AHEAD / 2) {
        return out;
    }
    k.saturating_add(GO_AHEAD).min(steps)
}

/// Steps that take about [`SPAWN_AHEAD`] of wall time by step `k`, `running` after the run
/// began (its pauses taken out): at the pace of the run so far once 100 steps are in, before
/// that at the `--realtime` factor's pace, or at 20 us a step as fast as possible.
fn steps_in_spawn_ahead(k: u64, running: Duration, realtime: Option<f64>, period: f64) -> u64 {
    let per_step = match (k >= 100, realtime) {
        (true, _) => running.as_secs_f64() / k as f64,
        (false, Some(factor)) => period / factor,
        (false, None) => 20e-6,
    };
    (SPAWN_AHEAD.as_secs_f64() / per_step.max(1e-7)).ceil() as u64
}

/// When step `k` of period `period` \[s\] is due under `--realtime` at `factor` (2.0: twice as
/// fast as real time), after the pacing's origin; `None` for a time no [`Duration`] holds.
fn due_after(k: u64, period: f64, factor: f64) -> Option<Duration> {
    Duration::try_from_secs_f64(k as f64 * period / factor).ok()
}

/// How long to sleep at `now` for a step `due` then (never due: `None`): at most [`SLICE`];
/// `None` once it is due.
fn wait_for(due: Option<Instant>, now: Instant) -> Option<Duration> {
    match due {
        Some(due) => due.checked_duration_since(now).filter(|w| !w.is_zero()).map(|w| w.min(SLICE)),
        None => Some(SLICE),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn go_aheads_are_refilled_to_go_ahead_steps_once_half_are_used_never_past_the_last_step() {
        let half = GO_AHEAD / 2;
        assert_eq!(go_ahead_until(0, 0, 1000), GO_AHEAD, "at the start: a full window");
        assert_eq!(go_ahead_until(100 + half - 1, 100, 1000), 100 + GO_AHEAD, "half used");
        assert_eq!(go_ahead_until(100 + half, 100, 1000), 100 + half, "fewer used: nothing");
        assert_eq!(go_ahead_until(990, 990, 1000), 1000, "the run's last step");
        assert_eq!(go_ahead_until(5, 10, 1000), 10 + GO_AHEAD, "after a decided step");
        assert_eq!(go_ahead_until(u64::MAX, u64::MAX - 1, u64::MAX), u64::MAX, "saturated");
        assert_eq!(go_ahead_until(0, u64::MAX - 1, u64::MAX), u64::MAX, "no overflow");
    }

    #[test]
    fn the_steps_ahead_of_a_swap_follow_the_realtime_factor_then_the_runs_own_pace() {
        let none = Duration::ZERO;
        // 300 ms at 1 ms a step; twice as fast: 600 steps; as fast as possible, 20 us a step.
        assert_eq!(steps_in_spawn_ahead(0, none, Some(1.0), 1e-3), 300);
        assert_eq!(steps_in_spawn_ahead(99, none, Some(2.0), 1e-3), 600);
        assert_eq!(steps_in_spawn_ahead(99, none, Some(0.5), 1e-3), 150);
        assert_eq!(steps_in_spawn_ahead(0, none, None, 1e-3), 15_000);
        // From step 100 on, the run's own pace: 1 s for 100 steps is 10 ms a step.
        let second = Duration::from_secs(1);
        assert_eq!(steps_in_spawn_ahead(100, second, Some(1.0), 1e-3), 30);
        assert_eq!(steps_in_spawn_ahead(200, second, None, 1e-3), 60);
        // A run that took no time yet: bounded by 100 ns a step, no division by zero.
        assert_eq!(steps_in_spawn_ahead(100, none, None, 1e-3), 3_000_000);
    }

    #[test]
    fn a_step_is_due_at_its_simulated_time_over_the_realtime_factor() {
        assert_eq!(due_after(0, 1e-3, 1.0), Some(Duration::ZERO));
        assert_eq!(due_after(500, 1e-3, 1.0), Some(Duration::from_secs_f64(0.5)));
        assert_eq!(due_after(500, 1e-3, 2.0), Some(Duration::from_secs_f64(0.25)));
        assert_eq!(due_after(500, 1e-3, 0.5), Some(Duration::from_secs_f64(1.0)));
        assert_eq!(due_after(u64::MAX, 1.0, 1e-300), None, "past any Duration");
    }

    #[test]
    fn pacing_sleeps_in_slices_until_the_step_is_due() {
        let now = Instant::now();
        assert_eq!(wait_for(Some(now), now), None, "due now");
        assert_eq!(wait_for(Some(now), now + SLICE), None, "due before now");
        let soon = Duration::from_millis(3);
        assert_eq!(wait_for(Some(now + soon), now), Some(soon));
        assert_eq!(wait_for(Some(now + 5 * SLICE), now), Some(SLICE), "one slice at a time");
        assert_eq!(wait_for(None, now), Some(SLICE), "never due: slices until terminated");
    }
}
