//! The supervisor's gate: every command is checked before the plant sees it, and a fallback
//! controller that lives in the supervisor (so it cannot die with the components) commands any
//! step whose command is missing or refused.

use crate::scenario::{MissPolicy, Scenario};
use crate::stages::{ControllerStage, StageError};
use controller::torque::TorqueMap;
use samples::{Command, Estimate, EventKind, InstanceId, Reference};

/// Why a command was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    /// No command arrived in time (deadline miss or dead process).
    Missing,
    /// The command came from an instance that is not active for this step.
    WrongSender(InstanceId),
    /// The command is for another step.
    WrongStep(u64),
    /// A torque is NaN or infinite.
    NonFinite,
    /// A wheel torque exceeds the limit.
    OverLimit(f64),
}

impl Refusal {
    /// The event kind to log for this refusal.
    pub fn event_kind(&self) -> EventKind {
        match self {
            Refusal::Missing => EventKind::DeadlineMiss,
            _ => EventKind::CommandRefused,
        }
    }

    /// A one-line description.
    pub fn describe(&self) -> String {
        match self {
            Refusal::Missing => "no command before the deadline".into(),
            Refusal::WrongSender(s) => format!("command from inactive instance {s}"),
            Refusal::WrongStep(k) => format!("command for step {k}"),
            Refusal::NonFinite => "non-finite torque".into(),
            Refusal::OverLimit(t) => format!("wheel torque {t:.3} N m over the limit"),
        }
    }
}

/// The approved actuation of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approved {
    /// Virtual torques to apply.
    pub tau_v: [f64; 3],
    /// Who produced them (a controller instance, or the supervisor's fallback).
    pub source: InstanceId,
    /// Why the active controller's command was not used, if it was not.
    pub refusal: Option<Refusal>,
}

/// The check every command passes before the plant applies it: from the instance active for
/// the step, for that step, finite, and within the wheel torque limit. The supervisor's gate
/// and the plant's arbiter ([`crate::arbiter`]) share it, so both judge a command alike.
#[derive(Clone, Debug)]
pub struct CommandCheck {
    torque: TorqueMap,
}

impl CommandCheck {
    /// The check of a scenario (its `Omega` and `tau_max`).
    pub fn new(scenario: &Scenario) -> Self {
        Self { torque: TorqueMap::new(&scenario.params, scenario.controller.config.tau_max) }
    }

    /// Checks `command` (if any) against step `step` and the active instance.
    pub fn check(
        &self,
        step: u64,
        active: InstanceId,
        command: Option<&Command>,
    ) -> Result<(), Refusal> {
        let c = command.ok_or(Refusal::Missing)?;
        if c.header.sender != active {
            return Err(Refusal::WrongSender(c.header.sender));
        }
        if c.header.step != step {
            return Err(Refusal::WrongStep(c.header.step));
        }
        if c.tau_v.iter().chain(c.tau.iter()).any(|v| !v.is_finite()) {
            return Err(Refusal::NonFinite);
        }
        // The wheel torques the plant will apply, not the ones the command claims.
        let peak = self.torque.wheel(&c.tau_v).amax();
        if peak > self.torque.tau_max() * (1.0 + 1e-9) {
            return Err(Refusal::OverLimit(peak));
        }
        Ok(())
    }
}

/// Checks commands and holds the fallback controller.
#[derive(Clone, Debug)]
pub struct Gate {
    check: CommandCheck,
    policy: MissPolicy,
    fallback: ControllerStage,
    last: [f64; 3],
    /// The last approved command carried `OBSTACLE_RELAXED`.
    relaxing: bool,
}

impl Gate {
    /// The gate of a scenario.
    pub fn new(scenario: &Scenario) -> Result<Self, StageError> {
        Ok(Self {
            check: CommandCheck::new(scenario),
            policy: scenario.timing.policy,
            fallback: ControllerStage::new(
                scenario,
                scenario.timing.fallback_law,
                InstanceId::SUPERVISOR,
            )?,
            last: [0.0; 3],
            relaxing: false,
        })
    }

    /// Whether an approved command flagged `OBSTACLE_RELAXED` (`relaxed`) begins a stretch of
    /// such commands (the previous approved one was not flagged).
    pub fn obstacle_relaxation_begins(&mut self, relaxed: bool) -> bool {
        let begins = relaxed && !self.relaxing;
        self.relaxing = relaxed;
        begins
    }

    /// The check a command passes.
    pub fn command_check(&self) -> &CommandCheck {
        &self.check
    }

    /// The policy applied to missing or refused commands.
    pub fn policy(&self) -> MissPolicy {
        self.policy
    }

    /// Makes `tau_v` the last applied torque (what `hold` applies again): the plant applied a
    /// command the gate did not approve, because it arrived as the deadline passed.
    pub fn applied(&mut self, tau_v: [f64; 3]) {
        self.last = tau_v;
    }

    /// Decides the actuation of a step. Under the fallback policy the fallback controller
    /// steps whenever its command is needed (the active command is refused), and every step
    /// if it carries a state from step to step ([`ControllerStage::carries_state`], so that
    /// its states stay warm and a takeover is smooth); a law without one answers a step from
    /// that step's inputs alone, and its command is the same whether it stepped before or
    /// not. `Err` means the policy is abort.
    pub fn approve(
        &mut self,
        active: InstanceId,
        command: Option<&Command>,
        estimate: &Estimate,
        reference: &Reference,
    ) -> Result<Approved, (Refusal, Option<StageError>)> {
        let approved = match self.check.check(estimate.header.step, active, command) {
            Ok(()) => {
                if self.policy == MissPolicy::Fallback && self.fallback.carries_state() {
                    // Kept warm: neither its command nor a failure of its step is used.
                    let _ = self.fallback.on_inputs(estimate, reference);
                }
                let c = command.expect("checked");
                Approved { tau_v: c.tau_v, source: active, refusal: None }
            }
            Err(refusal) => match self.policy {
                MissPolicy::Abort => return Err((refusal, None)),
                MissPolicy::Hold => Approved {
                    tau_v: self.last,
                    source: InstanceId::SUPERVISOR,
                    refusal: Some(refusal),
                },
                MissPolicy::Fallback => match self.fallback.on_inputs(estimate, reference) {
                    Ok(c) => Approved {
                        tau_v: c.tau_v,
                        source: InstanceId::SUPERVISOR,
                        refusal: Some(refusal),
                    },
                    Err(e) => return Err((refusal, Some(e))),
                },
            },
        };
        self.last = approved.tau_v;
        Ok(approved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lockstep::tick;
    use crate::stages::{EstimatorStage, PlannerStage, PlantStage};
    use controller::Law;
    use std::path::Path;

    /// The gate's fallback commands, at the steps whose command is missing, exactly what the
    /// same law stepped on every step commands: for LQR-3D, which steps only then, and for
    /// HSMC-ESO, which carries its yaw integral and steps every step.
    fn takes_over_as_if_warm(law: Law) {
        let text = include_str!("../../scenarios/rest_to_rest.toml");
        let mut scenario = Scenario::parse(text, Path::new("rest_to_rest.toml")).expect("scenario");
        scenario.timing.fallback_law = law;
        let (period, active) = (scenario.control_period_s, InstanceId::FIRST_CONTROLLER);
        let mut plant = PlantStage::new(&scenario).expect("plant");
        let mut estimator = EstimatorStage::new(&scenario).expect("estimator");
        let mut planner = PlannerStage::new(&scenario).expect("planner");
        let mut controller = ControllerStage::new(&scenario, Law::HsmcEso, active).expect("law");
        let mut warm = ControllerStage::new(&scenario, law, InstanceId::SUPERVISOR).expect("law");
        let mut gate = Gate::new(&scenario).expect("gate");
        let mut approved =
            Approved { tau_v: [0.0; 3], source: InstanceId::SUPERVISOR, refusal: None };
        let mut fallbacks = 0;
        for k in 0..600 {
            let t = tick(k, period, &approved, active);
            let (measurement, _) = plant.on_tick(&t).expect("plant step");
            let estimate = estimator.on_measurement(&measurement).expect("estimate");
            let reference = planner.on_tick(&t);
            let command = controller.on_inputs(&estimate, &reference).expect("command");
            let expected = warm.on_inputs(&estimate, &reference).expect("fallback");
            let missing = k % 97 == 96;
            let offered = (!missing).then_some(&command);
            approved = gate.approve(active, offered, &estimate, &reference).expect("approved");
            if missing {
                assert_eq!(approved.source, InstanceId::SUPERVISOR);
                assert_eq!(approved.tau_v, expected.tau_v, "step {k}: the fallback's torque");
                fallbacks += 1;
            } else {
                assert_eq!(approved.tau_v, command.tau_v, "step {k}: the command passes");
            }
        }
        assert_eq!(fallbacks, 6);
    }

    #[test]
    fn a_stateless_fallback_stepped_only_when_needed_commands_as_if_warm() {
        takes_over_as_if_warm(Law::Lqr3d);
    }

    #[test]
    fn a_fallback_with_a_yaw_integral_stays_warm() {
        takes_over_as_if_warm(Law::HsmcEso);
    }
}
