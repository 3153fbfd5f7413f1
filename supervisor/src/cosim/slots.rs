//! The samples of one lockstep step as they arrive, those that came early, who was heard from,
//! and the verdict on each command.

use crate::role::Role;
use bus::samples::command_flags::IDLE as IDLE_FLAG;
use bus::samples::{Command, Estimate, InstanceId, Measurement, PlantTruth, Reference, Tick};
use bus::step_buffer::StepBuffer;

/// The samples of step `step` received so far.
#[derive(Clone, Debug, Default)]
pub struct StepSlots {
    /// The step.
    pub step: u64,
    /// Plant output: what it applied, and who answers the step.
    pub tick: Option<Tick>,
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
    /// Wall time from the start of the step's collection to the arrival of its measurement,
    /// estimate, reference and command \[ns\] (one that came before is stamped at the
    /// collection's first look, about 0).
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

/// Samples that arrived before their step's collection began: the references the planner
/// publishes ahead, and the plant's, estimator's and controller's outputs of the steps after
/// the one being collected (the plant runs ahead of the supervisor's decisions on undecided
/// go-aheads).
#[derive(Debug, Default)]
pub struct Early {
    /// Ticks.
    pub ticks: StepBuffer<Tick>,
    /// Measurements.
    pub measurements: StepBuffer<Measurement>,
    /// Truth samples.
    pub truths: StepBuffer<PlantTruth>,
    /// Estimates.
    pub estimates: StepBuffer<Estimate>,
    /// References.
    pub references: StepBuffer<Reference>,
    /// Commands of later steps, judged when their step is collected.
    pub commands: Vec<Command>,
}

/// Moves the sample of `step` from `early` into an empty `slot`; true if it did.
fn fill<T: bus::samples::Record>(
    slot: &mut Option<T>,
    early: &mut StepBuffer<T>,
    step: u64,
) -> bool {
    if slot.is_none() {
        *slot = early.take(step);
        return slot.is_some();
    }
    false
}

impl StepSlots {
    /// Nothing received yet for `step`.
    pub fn new(step: u64) -> Self {
        Self { step, ..Self::default() }
    }

    /// Takes the samples of the step that are in `early`, stamped as arrived at `at_ns`.
    pub fn fill_from(&mut self, early: &mut Early, at_ns: u64) {
        let k = self.step;
        fill(&mut self.tick, &mut early.ticks, k);
        fill(&mut self.truth, &mut early.truths, k);
        for (i, arrived) in [
            fill(&mut self.measurement, &mut early.measurements, k),
            fill(&mut self.estimate, &mut early.estimates, k),
            fill(&mut self.reference, &mut early.references, k),
        ]
        .into_iter()
        .enumerate()
        {
            if arrived {
                self.arrival_ns[i] = at_ns;
            }
        }
    }

    /// Whether the plant's outputs are in (without them the step cannot go on).
    pub fn plant_done(&self) -> bool {
        self.tick.is_some() && self.measurement.is_some() && self.truth.is_some()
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
    active: InstanceId,
    known: impl Fn(InstanceId) -> bool,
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
        let header = Header { step, sim_time: 0.0, sender: InstanceId(sender) };
        Command { header, flags, ..Command::default() }
    }

    #[test]
    fn only_the_active_instances_first_command_of_the_step_is_accepted() {
        let known = |id: InstanceId| (100..=102).contains(&id.0);
        let judged = |c: Command, taken: bool| judge(&c, 7, InstanceId(101), known, taken);
        assert_eq!(judged(command(7, 101, 0), false), Verdict::Accept);
        assert!(matches!(judged(command(7, 101, 0), true), Verdict::Refuse(_)));
        assert!(matches!(judged(command(7, 100, 0), false), Verdict::Refuse(_)));
        assert!(matches!(judged(command(7, 666, 0), false), Verdict::Refuse(_)));
        assert!(matches!(judged(command(8, 101, 0), false), Verdict::Refuse(_)));
        assert_eq!(judged(command(6, 101, 0), false), Verdict::Ignore, "late");
        assert_eq!(judged(command(7, 102, IDLE_FLAG), false), Verdict::Ignore);
        assert!(
            matches!(judged(command(7, 666, IDLE_FLAG), false), Verdict::Refuse(_)),
            "a foreign process is refused even when it claims to be idle"
        );
    }

    #[test]
    fn the_culprit_is_the_first_role_of_the_chain_without_output() {
        let h = |step| Header { step, ..Header::default() };
        let mut slots = StepSlots::new(3);
        let mut early = Early::default();
        assert_eq!(slots.culprit(), Some(Role::Plant));
        early.measurements.push(Measurement { header: h(3), ..Default::default() }, None);
        early.truths.push(PlantTruth { header: h(3), ..Default::default() }, None);
        slots.fill_from(&mut early, 1);
        assert_eq!(slots.culprit(), Some(Role::Plant), "no tick: the plant is not done");
        early.ticks.push(Tick { header: h(3), ..Default::default() }, None);
        early.references.push(Reference { header: h(3), ..Default::default() }, None);
        early.estimates.push(Estimate { header: h(4), ..Default::default() }, None);
        slots.fill_from(&mut early, 2);
        assert_eq!(
            slots.culprit(),
            Some(Role::Estimator),
            "a reference does not clear the estimator, nor an estimate of the next step"
        );
        assert_eq!(slots.arrival_ns, [1, 0, 2, 0]);
        early.estimates.push(Estimate { header: h(3), ..Default::default() }, None);
        slots.fill_from(&mut early, 3);
        assert_eq!(slots.culprit(), Some(Role::Controller));
        assert!(early.estimates.has(4), "the next step's estimate waits for its step");
    }
}
