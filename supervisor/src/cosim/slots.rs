//! The samples of one lockstep step as they arrive, who was heard from, and the verdict on each
//! command.

use crate::roles::Role;
use bus::samples::command_flags::IDLE as IDLE_FLAG;
use bus::samples::{Command, Estimate, Measurement, PlantTruth, Reference};

/// The samples of step `step` received so far.
#[derive(Clone, Debug, Default)]
pub struct StepSlots {
    /// The step.
    pub step: u64,
    /// Plant output.
    pub measurement: Option<Measurement>,
    /// Plant output.
    pub truth: Option<PlantTruth>,
    /// Estimator output.
    pub estimate: Option<Estimate>,
    /// Planner output.
    pub reference: Option<Reference>,
    /// The active controller's command.
    pub command: Option<Command>,
    /// Wall time from the tick to the measurement, estimate, reference and command \[ns\].
    pub arrival_ns: [u64; 4],
    /// Whether each role sent anything at all (of any step) while this step was collected; a
    /// late component is heard, a hung one is not.
    pub heard: PerRole<bool>,
}

/// The roles in the order a step flows through them.
pub const CHAIN: [Role; 4] = [Role::Plant, Role::Estimator, Role::Planner, Role::Controller];

/// One value per role of the chain, indexed by [`Role`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PerRole<T> {
    /// The plant's.
    pub plant: T,
    /// The estimator's.
    pub estimator: T,
    /// The planner's.
    pub planner: T,
    /// The active controller's.
    pub controller: T,
}

impl<T> std::ops::Index<Role> for PerRole<T> {
    type Output = T;
    fn index(&self, role: Role) -> &T {
        match role {
            Role::Plant => &self.plant,
            Role::Estimator => &self.estimator,
            Role::Planner => &self.planner,
            Role::Controller => &self.controller,
        }
    }
}

impl<T> std::ops::IndexMut<Role> for PerRole<T> {
    fn index_mut(&mut self, role: Role) -> &mut T {
        match role {
            Role::Plant => &mut self.plant,
            Role::Estimator => &mut self.estimator,
            Role::Planner => &mut self.planner,
            Role::Controller => &mut self.controller,
        }
    }
}

/// Keeps `sample` in `slot` if it is of `step` and the slot is empty; true if kept.
fn put<T>(slot: &mut Option<T>, step: u64, sample_step: u64, sample: T) -> bool {
    let keep = sample_step == step && slot.is_none();
    if keep {
        *slot = Some(sample);
    }
    keep
}

impl StepSlots {
    /// Nothing received yet for `step`.
    pub fn new(step: u64) -> Self {
        Self { step, ..Self::default() }
    }

    /// Whether both plant outputs are in (without them the step cannot go on).
    pub fn plant_done(&self) -> bool {
        self.measurement.is_some() && self.truth.is_some()
    }

    /// Whether every sample of the step is in.
    pub fn complete(&self) -> bool {
        self.plant_done()
            && self.estimate.is_some()
            && self.reference.is_some()
            && self.command.is_some()
    }

    /// Whether the step still waits for an output of `role`.
    pub fn waits_for(&self, role: Role) -> bool {
        match role {
            Role::Plant => !self.plant_done(),
            Role::Estimator => self.estimate.is_none(),
            Role::Planner => self.reference.is_none(),
            Role::Controller => self.command.is_none(),
        }
    }

    /// The first role of the chain whose output is missing, given the plant's are in: the one
    /// to blame for a miss (the roles after it had nothing to work on).
    pub fn culprit(&self) -> Option<Role> {
        CHAIN.into_iter().find(|r| self.waits_for(*r))
    }

    /// Takes a measurement.
    pub fn put_measurement(&mut self, m: Measurement, at_ns: u64) {
        self.heard.plant = true;
        if put(&mut self.measurement, self.step, m.header.step, m) {
            self.arrival_ns[0] = at_ns;
        }
    }

    /// Takes a truth sample.
    pub fn put_truth(&mut self, t: PlantTruth) {
        self.heard.plant = true;
        put(&mut self.truth, self.step, t.header.step, t);
    }

    /// Takes an estimate.
    pub fn put_estimate(&mut self, e: Estimate, at_ns: u64) {
        self.heard.estimator = true;
        if put(&mut self.estimate, self.step, e.header.step, e) {
            self.arrival_ns[1] = at_ns;
        }
    }

    /// Takes a reference.
    pub fn put_reference(&mut self, r: Reference, at_ns: u64) {
        self.heard.planner = true;
        if put(&mut self.reference, self.step, r.header.step, r) {
            self.arrival_ns[2] = at_ns;
        }
    }

    /// Takes the accepted command (see [`judge`]).
    pub fn put_command(&mut self, c: Command, at_ns: u64) {
        self.command = Some(c);
        self.arrival_ns[3] = at_ns;
    }
}

/// What the supervisor does with a command.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// The active instance's command of this step.
    Accept,
    /// Ignored without a word: an idle command, or a late one (its step's deadline passed).
    Ignore,
    /// Refused and logged: the reason.
    Refuse(String),
}

/// Judges command `c` received during step `step`, whose active controller is `active`;
/// `known` tells whether an instance is a controller of this run, `have` whether step `step`
/// already has its command. The sender field is what the publisher claims: this stops a foreign
/// process that uses its own id, not one that forges the active id (that one can at most
/// duplicate a command, which is refused, or race the real one).
pub fn judge(
    c: &Command,
    step: u64,
    active: u64,
    known: impl Fn(u64) -> bool,
    have: bool,
) -> Verdict {
    let sender = c.header.sender;
    if !known(sender) {
        return Verdict::Refuse(format!(
            "command for step {} from instance {sender}, not a controller of this run",
            c.header.step
        ));
    }
    if c.flags & IDLE_FLAG != 0 || c.header.step < step {
        return Verdict::Ignore;
    }
    if sender != active {
        return Verdict::Refuse(format!(
            "command for step {} from instance {sender}, not the active controller {active}",
            c.header.step
        ));
    }
    if c.header.step > step {
        return Verdict::Refuse(format!(
            "command for future step {} from instance {sender} during step {step}",
            c.header.step
        ));
    }
    if have {
        return Verdict::Refuse(format!("second command for step {step} from instance {sender}"));
    }
    Verdict::Accept
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::samples::Header;

    fn command(step: u64, sender: u64, flags: u64) -> Command {
        Command { header: Header { step, sim_time: 0.0, sender }, flags, ..Command::default() }
    }

    #[test]
    fn only_the_active_instances_first_command_of_the_step_is_accepted() {
        let known = |id| (100..=102).contains(&id);
        assert_eq!(judge(&command(7, 101, 0), 7, 101, known, false), Verdict::Accept);
        assert!(matches!(judge(&command(7, 101, 0), 7, 101, known, true), Verdict::Refuse(_)));
        assert!(matches!(judge(&command(7, 100, 0), 7, 101, known, false), Verdict::Refuse(_)));
        assert!(matches!(judge(&command(7, 666, 0), 7, 101, known, false), Verdict::Refuse(_)));
        assert!(matches!(judge(&command(8, 101, 0), 7, 101, known, false), Verdict::Refuse(_)));
        assert_eq!(judge(&command(6, 101, 0), 7, 101, known, false), Verdict::Ignore, "late");
        assert_eq!(judge(&command(7, 102, IDLE_FLAG), 7, 101, known, false), Verdict::Ignore);
        assert!(
            matches!(judge(&command(7, 666, IDLE_FLAG), 7, 101, known, false), Verdict::Refuse(_)),
            "a foreign process is refused even when it claims to be idle"
        );
    }

    #[test]
    fn the_culprit_is_the_first_role_of_the_chain_without_output() {
        let mut slots = StepSlots::new(3);
        assert_eq!(slots.culprit(), Some(Role::Plant));
        slots.put_measurement(
            Measurement { header: Header { step: 3, ..Header::default() }, ..Default::default() },
            1,
        );
        slots.put_truth(PlantTruth {
            header: Header { step: 3, ..Header::default() },
            ..Default::default()
        });
        assert_eq!(slots.culprit(), Some(Role::Estimator));
        slots.put_reference(
            Reference { header: Header { step: 3, ..Header::default() }, ..Default::default() },
            2,
        );
        assert_eq!(
            slots.culprit(),
            Some(Role::Estimator),
            "a reference does not clear the estimator"
        );
        slots.put_estimate(
            Estimate { header: Header { step: 2, ..Header::default() }, ..Default::default() },
            3,
        );
        assert_eq!(slots.culprit(), Some(Role::Estimator), "a stale estimate is heard, not taken");
        assert!(slots.heard.estimator);
        slots.put_estimate(
            Estimate { header: Header { step: 3, ..Header::default() }, ..Default::default() },
            4,
        );
        assert_eq!(slots.culprit(), Some(Role::Controller));
    }
}
