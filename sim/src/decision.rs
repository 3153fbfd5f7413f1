//! The lockstep's decisions at the end of a step and the events that say them, shared by the
//! in-process runner ([`crate::lockstep`]) and the multi-process supervisor, so that the same
//! fault gives the same actuation and the same events in both. What depends on the wall clock
//! (how long a wait took, when an exit was noticed) is not in these texts: the supervisor logs
//! it apart, as wall-clock events.

use crate::gate::{Approved, Gate, Refusal};
use crate::scenario::MissPolicy;
use samples::{Command, Estimate, EventKind, InstanceId, Reference, command_flags};

/// An event to log: its kind, the instance it is about, its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    /// The kind.
    pub kind: EventKind,
    /// The instance it is about.
    pub subject: InstanceId,
    /// What happened.
    pub text: String,
}

/// The decision of one step: the actuation, the events, and whether it counts as a fault.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// What the plant applies next.
    pub approved: Approved,
    /// The events of the decision, in order.
    pub notes: Vec<Note>,
}

impl Decision {
    /// Whether the active controller's command was not used (a fault of the run).
    pub fn is_fault(&self) -> bool {
        self.approved.refusal.is_some()
    }
}

/// Decides step `step`'s actuation with the gate: the active instance's command if it passes,
/// else what the policy says, with a refusal event (a missing command has its own
/// [`deadline_miss`] event, logged by the runner that waited for it) and a fallback or hold
/// event; and an [`EventKind::ObstacleRelaxed`] event when the approved command begins a
/// stretch of commands whose safety filter relaxed the obstacle barrier. `Err` is the abort
/// policy's refusal and its reason.
pub fn decide(
    gate: &mut Gate,
    active: InstanceId,
    command: Option<&Command>,
    estimate: &Estimate,
    reference: &Reference,
) -> Result<Decision, (Refusal, String)> {
    let approved = gate.approve(active, command, estimate, reference).map_err(|(refusal, e)| {
        let why =
            e.map_or(refusal.describe(), |e| format!("{}; fallback: {e}", refusal.describe()));
        (refusal, why)
    })?;
    let mut notes = Vec::new();
    if let Some(refusal) = approved.refusal {
        if refusal != Refusal::Missing {
            let subject = command.map_or(active, |c| c.header.sender);
            notes.push(Note { kind: refusal.event_kind(), subject, text: refusal.describe() });
        }
        let text = match gate.policy() {
            MissPolicy::Hold => "the last command is held this step",
            _ => "fallback commands this step",
        };
        notes.push(Note {
            kind: EventKind::Fallback,
            subject: InstanceId::SUPERVISOR,
            text: text.into(),
        });
    }
    let relaxed = command.filter(|_| approved.refusal.is_none());
    let flagged = relaxed.is_some_and(|c| c.flags & command_flags::OBSTACLE_RELAXED != 0);
    if gate.obstacle_relaxation_begins(flagged) {
        notes.push(Note {
            kind: EventKind::ObstacleRelaxed,
            subject: relaxed.map_or(active, |c| c.header.sender),
            text: OBSTACLE_RELAXED_TEXT.into(),
        });
    }
    Ok(Decision { approved, notes })
}

/// The text of an [`EventKind::ObstacleRelaxed`] event.
pub const OBSTACLE_RELAXED_TEXT: &str = "the safety filter relaxed the obstacle barrier: no \
     torque within the tilt bound and the torque limit keeps every obstacle row";

/// The text of a deadline miss: what is missing for step `step`, and from which role of the
/// chain (the first that did not deliver).
pub fn deadline_miss(step: u64, missing: &[&str], culprit: &str) -> String {
    format!("no {} for step {step} (from the {culprit})", missing.join(", "))
}

/// The text of a failed component and its restart: `restart 1 of 3`, or, past the budget,
/// that none is left (the run then gives up).
pub fn component_fault(
    role: &str,
    id: InstanceId,
    cause: &str,
    step: u64,
    restart: u32,
    max: u32,
) -> String {
    if restart > max {
        format!("{role} {id} {cause} at step {step}; no restart left (timing.max_restarts = {max})")
    } else {
        format!("{role} {id} {cause} at step {step}; restart {restart} of {max}")
    }
}

/// Why a controller whose step returned an error ended (it reported the failure itself).
pub const FAILED_STEP: &str = "failed (its step returned an error)";

/// The text of a controller swap: `why` says what caused it, `what` is the new controller.
pub fn swap(old: InstanceId, new: InstanceId, why: &str, what: &str) -> String {
    // What it is goes last: a long command line is what the event's text may cut.
    format!("controller {old} -> {new}{why} ({what})")
}

/// [`swap`]'s `why` for a replacement of a failed instance.
pub const REPLACING_FAILED: &str = ", replacing a failed instance";
