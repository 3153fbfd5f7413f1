//! The plant's arbiter: what the plant applies over `[t_{k-1}, t_k]`, decided where the plant
//! takes its input, so that the supervisor is not a hand-over of the step.
//!
//! Step `k` may run once the supervisor's [`Go`] of step `k` is in. A decided `Go` says what to
//! apply (the first step, a fallback or held command, a restarted plant's step). An undecided
//! one leaves it to the plant: it applies the command of step `k - 1` from the controller that
//! was active at `k - 1`, if the command passes the gate's check ([`CommandCheck`]); a command
//! that does not pass is never applied, and the plant waits for the decided `Go` the
//! supervisor sends for it. The command of a step is the first one of that step from that
//! controller, passed or refused, as in the supervisor's gate (`supervisor::cosim::judge`): a
//! refused command followed by a valid one is still a refused step. Whichever of a late command and a decided `Go` arrives first is
//! applied, and the [`Tick`] the plant publishes says which it was.

use std::collections::BTreeMap;

use samples::command_flags::IDLE;
use samples::{Command, Go, Header, InstanceId, Tick};

use crate::gate::CommandCheck;

/// What the plant has received for the steps it has not run yet.
#[derive(Clone, Debug)]
pub struct Arbiter {
    check: CommandCheck,
    /// The step the plant runs next.
    next: u64,
    /// The controller active at `next - 1` (whose command of that step is applied).
    previous_active: InstanceId,
    /// Its process, as the supervisor's `Go` of step `next - 1` named it ([`Go::active_pid`]);
    /// 0 until the plant has run a step on a `Go` (then no command is taken).
    previous_active_pid: u32,
    /// The newest `Go` of each step not run yet (a decided one is never replaced by an
    /// undecided one).
    gos: BTreeMap<u64, Go>,
    /// The first command of step `next - 1` from `previous_active` (idle ones aside), and
    /// whether it passed the check.
    command: Option<(Command, bool)>,
}

impl Arbiter {
    /// The arbiter of a plant whose next step is `next`, after a step answered by
    /// `previous_active` (for a fresh plant: step 0, and any id).
    pub fn new(check: CommandCheck, next: u64, previous_active: InstanceId) -> Self {
        let gos = BTreeMap::new();
        Self { check, next, previous_active, previous_active_pid: 0, gos, command: None }
    }

    /// The arbiter of a fresh plant.
    pub fn fresh(check: CommandCheck) -> Self {
        Self::new(check, 0, InstanceId::FIRST_CONTROLLER)
    }

    /// Takes a `Go`. One of a step already run is too late and ignored; a decided one voids
    /// the undecided ones of later steps (they were sent before the supervisor had to decide).
    pub fn push_go(&mut self, go: Go) {
        let step = go.header.step;
        if step < self.next {
            return;
        }
        if go.decided != 0 {
            self.gos.retain(|s, _| *s < step);
        } else if self.gos.get(&step).is_some_and(|held| held.decided != 0) {
            return;
        }
        self.gos.insert(step, go);
    }

    /// Takes a command published by process `origin` (iceoryx2's record of its publisher, see
    /// `bus::Subscriber::drain_from`): kept if it is the first of step `next - 1` from the
    /// controller active then (idle commands aside), with whether it passes the check. Later
    /// ones of that step are ignored, whatever the first one's verdict, and so is a command
    /// that names the active controller but comes from another process (which the supervisor
    /// logs as forged).
    pub fn push_command(&mut self, command: Command, origin: u32) {
        let Some(step) = self.next.checked_sub(1) else { return };
        let (sender, idle) = (command.header.sender, command.flags & IDLE != 0);
        let own = origin != 0 && origin == self.previous_active_pid;
        let of_step = sender == self.previous_active && command.header.step == step;
        if self.command.is_some() || !of_step || !own {
            return;
        }
        if !idle {
            let passed = self.check.check(step, self.previous_active, Some(&command)).is_ok();
            self.command = Some((command, passed));
        }
    }

    /// The tick of the next step, if its actuation is decided: taken out, the step counts as
    /// run.
    pub fn take(&mut self) -> Option<Tick> {
        let go = *self.gos.get(&self.next)?;
        let (tau_v, source) = if go.decided != 0 {
            (go.tau_v, go.source)
        } else {
            let Some((c, true)) = &self.command else { return None };
            (c.tau_v, c.header.sender)
        };
        self.gos.remove(&self.next);
        self.next += 1;
        self.previous_active = go.active_controller;
        self.previous_active_pid = u32::try_from(go.active_pid).unwrap_or(0);
        self.command = None;
        let header = Header { sender: InstanceId::PLANT, ..go.header };
        Some(Tick { header, tau_v, source, active_controller: go.active_controller })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;
    use std::path::Path;

    const ACTIVE: InstanceId = InstanceId::FIRST_CONTROLLER;
    const NEXT: InstanceId = InstanceId::controller(1);
    /// The process of [`ACTIVE`] (every `Go` of these tests names it).
    const ACTIVE_PID: u32 = 4000;
    /// Another controller process of the run.
    const OTHER_PID: u32 = 4001;

    fn check() -> CommandCheck {
        let text = include_str!("../../scenarios/rest_to_rest.toml");
        let scenario = Scenario::parse(text, Path::new("rest_to_rest.toml")).expect("scenario");
        CommandCheck::new(&scenario)
    }

    fn arbiter() -> Arbiter {
        Arbiter::fresh(check())
    }

    fn go(step: u64, decided: Option<[f64; 3]>, active: InstanceId) -> Go {
        Go {
            header: Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId::SUPERVISOR },
            active_controller: active,
            decided: u64::from(decided.is_some()),
            tau_v: decided.unwrap_or_default(),
            source: InstanceId::SUPERVISOR,
            active_pid: u64::from(ACTIVE_PID),
        }
    }

    fn command(step: u64, sender: InstanceId, tau_v: [f64; 3]) -> Command {
        Command { header: Header { step, sim_time: 0.0, sender }, tau_v, ..Command::default() }
    }

    /// Step 0 runs on its decided `Go`; returns the arbiter at step 1.
    fn started() -> Arbiter {
        let mut a = arbiter();
        assert_eq!(a.take(), None, "no go, no step");
        a.push_go(go(0, Some([0.0; 3]), ACTIVE));
        assert_eq!(a.take().expect("step 0").header.step, 0);
        a
    }

    #[test]
    fn an_undecided_step_runs_on_the_active_controllers_valid_command() {
        let mut a = started();
        a.push_go(go(1, None, ACTIVE));
        assert_eq!(a.take(), None, "the go alone does not decide");
        a.push_command(command(0, NEXT, [0.1; 3]), ACTIVE_PID);
        a.push_command(command(1, ACTIVE, [0.1; 3]), ACTIVE_PID);
        assert_eq!(a.take(), None, "another instance's or another step's command is not taken");
        let mut idle = command(0, ACTIVE, [0.4; 3]);
        idle.flags = IDLE;
        a.push_command(idle, ACTIVE_PID);
        a.push_command(command(0, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        a.push_command(command(0, ACTIVE, [0.3, 0.0, 0.0]), ACTIVE_PID);
        let tick = a.take().expect("step 1");
        assert_eq!((tick.header.step, tick.header.sender), (1, InstanceId::PLANT));
        assert_eq!((tick.tau_v, tick.source), ([0.2, 0.0, 0.0], ACTIVE), "the first one counts");
    }

    #[test]
    fn a_command_naming_the_active_controller_from_another_process_is_not_taken() {
        let mut a = started();
        a.push_go(go(1, None, ACTIVE));
        a.push_command(command(0, ACTIVE, [0.3; 3]), OTHER_PID);
        a.push_command(command(0, ACTIVE, [0.3; 3]), 0);
        assert_eq!(a.take(), None, "forged: not from the active controller's process");
        a.push_command(command(0, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        assert_eq!(a.take().expect("step 1").tau_v, [0.2, 0.0, 0.0], "its own command counts");
    }

    #[test]
    fn a_restarted_plant_takes_no_command_before_its_first_go() {
        let mut a = Arbiter::new(check(), 5, ACTIVE);
        a.push_go(go(5, None, ACTIVE));
        a.push_command(command(4, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        assert_eq!(a.take(), None, "whose process commands step 4 is not known: decided");
        a.push_go(go(5, Some([0.1; 3]), ACTIVE));
        assert_eq!(a.take().expect("step 5").tau_v, [0.1; 3]);
    }

    #[test]
    fn a_command_that_fails_the_check_waits_for_the_decided_go() {
        let mut a = started();
        a.push_go(go(1, None, ACTIVE));
        a.push_command(command(0, ACTIVE, [f64::NAN, 0.0, 0.0]), ACTIVE_PID);
        a.push_command(command(0, ACTIVE, [1e6, 0.0, 0.0]), ACTIVE_PID);
        assert_eq!(a.take(), None, "NaN and over-limit commands are not applied");
        a.push_go(go(1, Some([0.5, 0.0, 0.0]), NEXT));
        let tick = a.take().expect("decided");
        assert_eq!((tick.tau_v, tick.source), ([0.5, 0.0, 0.0], InstanceId::SUPERVISOR));
        assert_eq!(tick.active_controller, NEXT, "the decided go names who answers");
    }

    #[test]
    fn a_refused_first_command_is_the_steps_command_even_if_a_valid_one_follows() {
        let mut a = started();
        a.push_go(go(1, None, ACTIVE));
        a.push_command(command(0, ACTIVE, [f64::NAN, 0.0, 0.0]), ACTIVE_PID);
        a.push_command(command(0, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        assert_eq!(a.take(), None, "the first command was refused: the supervisor decides");
        a.push_go(go(1, Some([0.5, 0.0, 0.0]), ACTIVE));
        let tick = a.take().expect("decided");
        assert_eq!((tick.tau_v, tick.source), ([0.5, 0.0, 0.0], InstanceId::SUPERVISOR));
    }

    #[test]
    fn a_decided_go_wins_over_an_undecided_one_and_voids_later_ones() {
        let mut a = started();
        a.push_go(go(2, None, ACTIVE));
        a.push_go(go(1, Some([0.5, 0.0, 0.0]), ACTIVE));
        a.push_go(go(1, None, ACTIVE));
        a.push_command(command(0, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        let tick = a.take().expect("step 1");
        assert_eq!(tick.tau_v, [0.5, 0.0, 0.0], "decided, not the command");
        a.push_command(command(1, ACTIVE, [0.2, 0.0, 0.0]), ACTIVE_PID);
        assert_eq!(a.take(), None, "the undecided go of step 2 was voided");
        a.push_go(go(1, Some([0.9; 3]), ACTIVE));
        a.push_go(go(2, None, ACTIVE));
        assert_eq!(a.take().expect("step 2").tau_v, [0.2, 0.0, 0.0], "a late go is ignored");
    }
}
