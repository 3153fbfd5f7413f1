//! [`Session`]: a controller's side of the lockstep without the bus. It makes each step's
//! [`Input`] of the step's samples and the step's command of the controller's [`Output`]; the
//! process of [`serve`](crate::serve) and an in-process host both use it, so a controller
//! commands the same torques wherever it runs.

use bus::samples::{Admission, Command, Estimate, Header, Reference, command_flags};
use controller::ControlError;
use controller::safety::TiltFilter;

use crate::io::{Input, Limits, Output};
use crate::safety::{estimate_of, filter_of, obstacles_of};

/// One admitted controller instance: the run's limits, its `[safety]` filter and whether its
/// first step takes over from another controller.
#[derive(Clone, Debug)]
pub struct Session {
    limits: Limits,
    /// The run's `[safety]` filter, when it is on: every command passes through it.
    safety: Option<TiltFilter>,
    /// This instance replaces another one: its first step takes over.
    takes_over: bool,
    started: bool,
}

impl Session {
    /// The session `admission` opens (its limits, robot, filter and `takes_over`).
    pub fn of(admission: &Admission) -> Result<Self, ControlError> {
        Ok(Self {
            limits: Limits::of(admission),
            safety: filter_of(admission)?,
            takes_over: admission.takes_over != 0,
            started: false,
        })
    }

    /// The run's limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Makes the next step the first of a controller that takes over from another one.
    pub fn take_over(&mut self) {
        (self.takes_over, self.started) = (true, false);
    }

    /// The input of step `estimate.header.step`, with the torque the plant applied over the
    /// last interval; the first one after [`Session::of`] or [`Session::take_over`] says
    /// `taking_over` when the session takes over.
    pub fn input(
        &mut self,
        estimate: Estimate,
        reference: Reference,
        applied_tau_v: [f64; 3],
    ) -> Input {
        let input = Input {
            step: estimate.header.step,
            time: estimate.header.sim_time,
            estimate,
            reference,
            applied_tau_v,
            limits: self.limits,
            taking_over: !self.started && self.takes_over,
        };
        self.started = true;
        input
    }

    /// The command of `output` at `input`'s step (header left default: the sender stamps it),
    /// with its absent diagnostics derived, through the run's `[safety]` filter when it is on
    /// (the controller's torques are then the nominal ones).
    pub fn command(&mut self, input: &Input, output: &Output) -> Command {
        let reserved =
            command_flags::IDLE | command_flags::SAFETY_FILTERED | command_flags::OBSTACLE_RELAXED;
        let own_flags = output.flags & !reserved;
        let mut command = Command {
            header: Header::default(),
            tau_v: output.tau_v,
            tau: output.tau.unwrap_or_else(|| self.limits.wheel_torques(&output.tau_v)),
            nominal_tau_v: output.nominal_tau_v.unwrap_or(output.tau_v),
            barrier: output.barrier.unwrap_or_else(|| self.limits.barrier(&input.estimate.q)),
            flags: own_flags,
            ..Command::default()
        };
        if let Some(safety) = &mut self.safety {
            let estimate = estimate_of(&input.estimate);
            let reference = obstacles_of(&input.reference);
            let safe = safety.filter_reference_command(&estimate, &reference, &output.tau_v);
            (command.tau_v, command.tau) = (safe.tau_v, safe.tau);
            command.flags |= safe.flags;
            command.active_rows = safe.rows.mask;
            command.obstacle_multiplier = safe.rows.obstacle_multiplier;
            command.obstacle_margin = safe.rows.obstacle_margin;
        }
        command
    }
}
