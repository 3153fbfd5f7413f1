//! Which controller instance is active, which are starting to replace it (scripted swaps,
//! swaps requested from another terminal, restarts after a crash), which attached ones wait as
//! standbys, and which are being retired.

use sim::InstanceId;
use sim::scenario::ControllerSpec;
use std::collections::VecDeque;
use std::time::Instant;

/// Why a controller instance is being started.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Why {
    /// A scripted `[[events]]` swap.
    Scheduled,
    /// A `ControlRequest` from instance `by`, received at step `step`.
    Requested {
        /// The requester's instance id.
        by: InstanceId,
        /// The step during which the request arrived.
        step: u64,
        /// When it arrived.
        at: Instant,
    },
    /// The active instance died or hung.
    Restart,
}

/// What a controller instance is.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A process the supervisor started (and restarts the same way).
    Spawned(ControllerSpec),
    /// A process the user started and attached (`--run <run-id>`): not the supervisor's to
    /// restart.
    Attached {
        /// What it says it is.
        describe: String,
    },
}

impl Kind {
    /// A law name or command line.
    pub fn describe(&self) -> String {
        match self {
            Kind::Spawned(spec) => spec.describe(),
            Kind::Attached { describe } => format!("attached: {describe}"),
        }
    }
}

/// A controller instance that has been started but is not active yet.
#[derive(Clone, Debug)]
pub struct Pending {
    /// Its instance id.
    pub instance: InstanceId,
    /// What it is.
    pub kind: Kind,
    /// The step it must be active at (the supervisor waits for it to be ready before that
    /// tick), or `None`: at the first step boundary after it is ready.
    pub due: Option<u64>,
    /// Why it was started.
    pub why: Why,
}

/// A requested swap whose new instance has not commanded a step yet: the old instance still
/// runs, and is active again if the new one fails first.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The instance switched away from.
    pub old: InstanceId,
    old_kind: Kind,
    /// Who asked for the swap.
    pub by: InstanceId,
}

/// The controller instances of a run.
#[derive(Clone, Debug)]
pub struct Controllers {
    trial: Option<Trial>,
    first: ControllerSpec,
    active: InstanceId,
    active_kind: Kind,
    started: u64,
    known: Vec<InstanceId>,
    pending: Vec<Pending>,
    standby: Vec<(InstanceId, Kind)>,
    retiring: Vec<InstanceId>,
    retired: Vec<InstanceId>,
    scheduled: VecDeque<(u64, ControllerSpec)>,
    said: Vec<(InstanceId, String)>,
}

impl Controllers {
    /// The run's first controller (`InstanceId::FIRST_CONTROLLER`, made as `first`) and the scripted
    /// swaps `(step, controller)` still to come.
    pub fn new(first: ControllerSpec, schedule: Vec<(u64, ControllerSpec)>) -> Self {
        Self {
            trial: None,
            active: InstanceId::FIRST_CONTROLLER,
            active_kind: Kind::Spawned(first.clone()),
            first,
            started: 0,
            known: vec![InstanceId::FIRST_CONTROLLER],
            pending: Vec::new(),
            standby: Vec::new(),
            retiring: Vec::new(),
            retired: Vec::new(),
            scheduled: schedule.into(),
            said: Vec::new(),
        }
    }

    /// The instance that must answer the current step.
    pub fn active(&self) -> InstanceId {
        self.active
    }

    /// How to replace the active instance when it fails: the same way it was made, or, for an
    /// attached one, which the supervisor cannot start again, as the run's first controller.
    pub fn replacement(&self) -> ControllerSpec {
        match &self.active_kind {
            Kind::Spawned(spec) => spec.clone(),
            Kind::Attached { .. } => self.first.clone(),
        }
    }

    /// Whether `id` is a controller instance of this run (started or admitted).
    pub fn is_known(&self, id: InstanceId) -> bool {
        self.known.contains(&id)
    }

    /// Admits an attached process as standby instance `id`.
    pub fn attach(&mut self, id: InstanceId, describe: &str) {
        self.known.push(id);
        self.standby.push((id, Kind::Attached { describe: describe.to_owned() }));
    }

    /// Attached standbys, in the order they joined.
    pub fn standbys(&self) -> impl Iterator<Item = &(InstanceId, Kind)> + '_ {
        self.standby.iter()
    }

    /// Turns standby `id` into a pending instance that becomes active at the next boundary.
    pub fn promote(&mut self, id: InstanceId, why: Why) -> Option<()> {
        let index = self.standby.iter().position(|(s, _)| *s == id)?;
        let (instance, kind) = self.standby.remove(index);
        self.pending.push(Pending { instance, kind, due: None, why });
        Some(())
    }

    /// Forgets standby `id` (it ended).
    pub fn drop_standby(&mut self, id: InstanceId) -> bool {
        let before = self.standby.len();
        self.standby.retain(|(s, _)| *s != id);
        self.standby.len() != before
    }

    /// What instance `id` is (a law name or command line), as far as this run knows.
    pub fn describe(&self, id: InstanceId) -> String {
        self.kind_of(id).map_or_else(String::new, Kind::describe)
    }

    /// Records what admitted instance `id` said it is at its join.
    pub fn said(&mut self, id: InstanceId, describe: &str) {
        self.said.retain(|(i, _)| *i != id);
        self.said.push((id, describe.to_owned()));
    }

    /// What `ballbot ps` shows of instance `id`: for a program the supervisor started
    /// (`exec`), what it said it is at its join (the proxy of a remote controller says
    /// `remote: <what the remote is> via <locator>`); else [`Self::describe`].
    pub fn listed(&self, id: InstanceId) -> String {
        let said = self.said.iter().find(|(i, _)| *i == id).map(|(_, s)| s.clone());
        match (self.kind_of(id), said) {
            (Some(Kind::Spawned(ControllerSpec::Exec(_))), Some(said)) => said,
            _ => self.describe(id),
        }
    }

    /// The kind of instance `id`, if it is active, pending or a standby.
    fn kind_of(&self, id: InstanceId) -> Option<&Kind> {
        if id == self.active {
            return Some(&self.active_kind);
        }
        self.pending
            .iter()
            .map(|p| (p.instance, &p.kind))
            .chain(self.standby.iter().map(|(i, k)| (*i, k)))
            .find(|(i, _)| *i == id)
            .map(|(_, k)| k)
    }

    /// Whether `id` was retired by a swap (it exits when told).
    pub fn is_retired(&self, id: InstanceId) -> bool {
        self.retired.contains(&id)
    }

    /// A fresh instance id: the n-th controller started in a run is [`InstanceId::controller`]`(n)`.
    pub fn new_instance(&mut self) -> InstanceId {
        self.started += 1;
        let id = InstanceId::controller(self.started);
        self.known.push(id);
        id
    }

    /// Registers a started, not yet active instance.
    pub fn add_pending(&mut self, pending: Pending) {
        self.pending.push(pending);
    }

    /// The pending instance `id`, if any.
    pub fn pending(&self, id: InstanceId) -> Option<&Pending> {
        self.pending.iter().find(|p| p.instance == id)
    }

    /// Removes the pending instance `id` (it died or never became ready).
    pub fn drop_pending(&mut self, id: InstanceId) -> Option<Pending> {
        let index = self.pending.iter().position(|p| p.instance == id)?;
        Some(self.pending.remove(index))
    }

    /// Whether a requested swap is under way.
    pub fn request_pending(&self) -> bool {
        self.pending.iter().any(|p| matches!(p.why, Why::Requested { .. }))
    }

    /// Instances that must be ready before the tick of `step`.
    pub fn due_by(&self, step: u64) -> impl Iterator<Item = InstanceId> + '_ {
        self.pending.iter().filter(move |p| p.due.is_some_and(|d| d <= step)).map(|p| p.instance)
    }

    /// Pending instances started without a due step (requested swaps).
    pub fn undue(&self) -> impl Iterator<Item = InstanceId> + '_ {
        self.pending.iter().filter(|p| p.due.is_none()).map(|p| p.instance)
    }

    /// Whether the active instance stays active at `step`: no instance is due by then, none
    /// started without a due step is `ready` (it becomes active at the next boundary), and no
    /// scripted swap falls on or before it.
    pub fn keeps_active(&self, step: u64, ready: impl Fn(InstanceId) -> bool) -> bool {
        self.pending.iter().all(|p| match p.due {
            Some(due) => due > step,
            None => !ready(p.instance),
        }) && self.scheduled.front().is_none_or(|(due, _)| *due > step)
    }

    /// The next scripted swap to start a process for, if its step is at most `ahead` steps after
    /// `step` and the one before it has been started already.
    pub fn next_scheduled(&mut self, step: u64, ahead: u64) -> Option<(u64, ControllerSpec)> {
        let waiting = self.pending.iter().any(|p| p.why == Why::Scheduled);
        match self.scheduled.front() {
            Some(&(due, _)) if !waiting && due <= step.saturating_add(ahead) => {
                self.scheduled.pop_front()
            }
            _ => None,
        }
    }

    /// Makes the first pending instance that is due at `step` (or ready, when it has no due
    /// step) the active one; returns the previous active instance and the new one's entry. At
    /// most one switch per step, as in the in-process runner.
    pub fn activate(
        &mut self,
        step: u64,
        ready: impl Fn(InstanceId) -> bool,
    ) -> Option<(InstanceId, Pending)> {
        let index = self
            .pending
            .iter()
            .enumerate()
            .filter(|(_, p)| match p.due {
                Some(due) => due <= step,
                None => ready(p.instance),
            })
            .min_by_key(|(i, p)| (p.due.unwrap_or(step), *i))
            .map(|(i, _)| i)?;
        let next = self.pending.remove(index);
        self.confirm();
        let old = std::mem::replace(&mut self.active, next.instance);
        let old_kind = std::mem::replace(&mut self.active_kind, next.kind.clone());
        match next.why {
            // On trial until it commands a step (see [`Self::confirm`], [`Self::revert`]).
            Why::Requested { by, .. } => self.trial = Some(Trial { old, old_kind, by }),
            Why::Scheduled | Why::Restart => {
                self.retiring.push(old);
                self.retired.push(old);
            }
        }
        Some((old, next))
    }

    /// The active instance has commanded a step: the one a requested swap switched away from
    /// is retired; returns the swap's trial, if one was on.
    pub fn confirm(&mut self) -> Option<Trial> {
        let trial = self.trial.take()?;
        self.retiring.push(trial.old);
        self.retired.push(trial.old);
        Some(trial)
    }

    /// The active instance `failed` ended before it commanded a step after a requested swap:
    /// the instance switched away from is active again (it still runs); returns the trial.
    pub fn revert(&mut self, failed: InstanceId) -> Option<Trial> {
        if self.active != failed {
            return None;
        }
        let trial = self.trial.take()?;
        self.active = trial.old;
        self.active_kind = trial.old_kind.clone();
        self.retired.push(failed);
        Some(trial)
    }

    /// Instances switched away from during the step that just ended: stop them now.
    pub fn take_retiring(&mut self) -> Vec<InstanceId> {
        std::mem::take(&mut self.retiring)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller::Law;
    use sim::scenario::ExecSpec;

    #[test]
    fn swaps_switch_one_instance_per_step_and_retire_the_old_one() {
        let (hsmc, pd) = (ControllerSpec::Law(Law::HsmcEso), ControllerSpec::Law(Law::PdEso));
        let mut c = Controllers::new(hsmc.clone(), vec![(10, pd.clone()), (20, hsmc)]);
        assert_eq!(c.next_scheduled(0, 5), None, "not yet within reach");
        assert_eq!(c.next_scheduled(5, 5), Some((10, pd.clone())));
        let id = c.new_instance();
        assert_eq!(id, InstanceId::controller(1));
        let kind = Kind::Spawned(pd.clone());
        c.add_pending(Pending { instance: id, kind, due: Some(10), why: Why::Scheduled });
        assert_eq!(c.next_scheduled(19, 5), None, "one scripted swap at a time");
        assert!(c.activate(9, |_| true).is_none(), "not due yet");
        assert_eq!(c.due_by(10).collect::<Vec<_>>(), vec![id]);
        let (old, next) = c.activate(10, |_| false).expect("due");
        assert_eq!((old, next.instance, c.active()), (InstanceId::FIRST_CONTROLLER, id, id));
        assert_eq!(c.replacement(), pd);
        assert_eq!(c.take_retiring(), vec![InstanceId::FIRST_CONTROLLER]);
        assert!(c.take_retiring().is_empty());
        let first = InstanceId::FIRST_CONTROLLER;
        assert!(c.is_known(first) && c.is_retired(first) && !c.is_known(InstanceId::controller(5)));
        let requested = c.new_instance();
        let why = Why::Requested { by: InstanceId::client(7), step: 12, at: Instant::now() };
        let kind = Kind::Spawned(ControllerSpec::Law(Law::Lqr3d));
        c.add_pending(Pending { instance: requested, kind, due: None, why });
        assert!(c.request_pending());
        assert!(c.activate(13, |_| false).is_none(), "a requested swap waits until ready");
        assert_eq!(c.activate(13, |i| i == requested).map(|(o, _)| o), Some(id));
    }

    #[test]
    fn a_requested_swap_retires_the_old_instance_only_once_the_new_one_commands() {
        let (hsmc, pd) = (ControllerSpec::Law(Law::HsmcEso), ControllerSpec::Law(Law::PdEso));
        let mut c = Controllers::new(hsmc.clone(), Vec::new());
        let first = InstanceId::FIRST_CONTROLLER;
        let by = InstanceId::client(7);
        let request = |c: &mut Controllers| {
            let id = c.new_instance();
            let why = Why::Requested { by, step: 1, at: Instant::now() };
            c.add_pending(Pending {
                instance: id,
                kind: Kind::Spawned(pd.clone()),
                due: None,
                why,
            });
            c.activate(2, |_| true).expect("ready");
            id
        };
        let failing = request(&mut c);
        assert!(c.take_retiring().is_empty() && !c.is_retired(first), "on trial");
        assert!(c.revert(first).is_none(), "only the instance on trial is reverted");
        let trial = c.revert(failing).expect("on trial");
        assert_eq!((trial.old, trial.by, c.active()), (first, by, first));
        assert_eq!(c.replacement(), hsmc, "the old kind is back");
        assert!(c.is_retired(failing) && !c.is_retired(first));
        let good = request(&mut c);
        assert_eq!(c.confirm().map(|t| t.old), Some(first));
        assert_eq!((c.active(), c.take_retiring()), (good, vec![first]));
        assert!(c.confirm().is_none() && c.revert(good).is_none(), "the swap holds");
    }

    #[test]
    fn an_attached_standby_is_promoted_and_replaced_by_the_first_controller() {
        let first = ControllerSpec::Law(Law::HsmcEso);
        let mut c = Controllers::new(first.clone(), Vec::new());
        let attached = InstanceId::attached(77);
        c.attach(attached, "python3 mine.py");
        assert!(c.is_known(attached));
        assert_eq!(c.standbys().count(), 1);
        let why = Why::Requested { by: InstanceId::client(7), step: 3, at: Instant::now() };
        assert!(c.promote(InstanceId::attached(78), why).is_none(), "not a standby");
        c.promote(attached, why).expect("standby");
        assert_eq!(c.standbys().count(), 0);
        let (old, next) = c.activate(4, |_| true).expect("ready");
        assert_eq!((old, next.instance), (InstanceId::FIRST_CONTROLLER, attached));
        assert_eq!(c.replacement(), first, "an attached controller cannot be restarted");
    }

    #[test]
    fn ps_lists_an_exec_controller_as_it_said_it_is_at_its_join() {
        let proxy = ExecSpec { argv: vec!["ballbot".into(), "remote-proxy".into()], cwd: None };
        let mut c = Controllers::new(ControllerSpec::Exec(proxy), Vec::new());
        let first = InstanceId::FIRST_CONTROLLER;
        assert_eq!(c.listed(first), "ballbot remote-proxy", "not joined yet");
        c.said(first, "remote: lqr-example (Rust) via tcp/10.0.0.1:7447");
        assert_eq!(c.listed(first), "remote: lqr-example (Rust) via tcp/10.0.0.1:7447");
        assert_eq!(c.describe(first), "ballbot remote-proxy", "the log keeps the command line");
        let mut law = Controllers::new(ControllerSpec::Law(Law::HsmcEso), Vec::new());
        law.said(first, "something else");
        assert_eq!(law.listed(first), law.describe(first), "a built-in law is its name");
    }
}
