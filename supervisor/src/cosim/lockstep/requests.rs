//! What other processes ask of the supervisor: the components' events (ready, failed step),
//! controllers' join requests (admitted, attached as a standby, or refused), and control requests
//! (`ballbot swap` to a law, a program or a standby, `ballbot ps`), with the requested swaps that
//! never got ready dropped.

use super::{Ended, Supervisor, fixed_instance, spawn_controller};
use crate::cosim::REPORT_GRACE;
use crate::cosim::controllers::{Kind, Pending, Why};
use crate::cosim::identity::{event_forgery, join_forgery};
use crate::cosim::slots::CHAIN;
use crate::role::{Role, parse_law};
use anyhow::{Result, anyhow, bail};
use bus::samples::{
    Admission, ControlKind, ControlRequest, Event, EventKind, Header, JoinRequest, PROTOCOL_VERSION,
};
use sim::InstanceId;
use sim::lockstep::{SampleSink, event};
use sim::scenario::{ControllerSpec, ExecSpec, FmuConfig};
use std::time::Instant;

impl<S: SampleSink> Supervisor<'_, S> {
    /// Takes events (components announcing themselves or their failed step), join requests and
    /// control requests.
    pub(super) fn drain_events(&mut self) -> Result<()> {
        let (mut events, me) = (Vec::new(), std::process::id());
        // The supervisor's own events are recorded as it emits them; another node of its
        // process (the remote controllers' gate of `ballbot run --listen`) is heard.
        self.ports.events.drain_from(|e, origin| {
            if origin != me || e.header.sender != InstanceId::SUPERVISOR {
                events.push((e, origin));
            }
        })?;
        for (e, origin) in events {
            let (procs, controllers) = (&self.procs, &self.controllers);
            let known =
                |id| controllers.is_known(id) || CHAIN.iter().any(|r| fixed_instance(*r) == id);
            let running = |id| procs.is_running(id);
            let owns = |id, pid| procs.owns(id, pid);
            if let Some(why) = event_forgery(&e, origin, known, running, owns) {
                self.emit(self.current, EventKind::Foreign, InstanceId::NONE, &why)?;
                continue;
            }
            // Logged at the step it arrived in (a node does not know the step when it starts),
            // or at its own step if that is later (a node of the chain running ahead): then
            // when the supervisor gets to that step.
            let step = e.header.step.max(self.current);
            let e = Event { header: Header { sender: e.header.sender, ..self.header(step) }, ..e };
            if step > self.current {
                self.early_events.push(e);
            } else {
                self.sink.record(&e);
            }
            if e.kind == EventKind::ComponentStart as u64 {
                self.procs.mark_ready(e.subject);
            }
            // A node whose step failed exits after its report: it has ended now, so that the
            // step is not waited for and the restart happens at the step of the failure.
            if e.kind == EventKind::ComponentFault as u64 {
                self.echo.echo(e.header.sender, e.text());
            }
            if e.kind == EventKind::ComponentFault as u64
                && self.failed_steps.insert(e.header.sender, e.text().to_owned()).is_none()
                && let Some(exit) = self.procs.end(e.header.sender, REPORT_GRACE)
            {
                self.ended.push(Ended { exit, hung: false, noticed: Instant::now(), step });
            }
        }
        let mut joins = Vec::new();
        self.ports.joins.drain_from(|j, origin| joins.push((j, origin)))?;
        for (j, origin) in joins {
            self.on_join(&j, origin)?;
        }
        let mut requests = Vec::new();
        self.ports.control.drain(|r| requests.push(r))?;
        for r in requests {
            self.on_control(&r)?;
        }
        Ok(())
    }

    /// Answers a controller's join request, published from process `origin`: admitted if it
    /// speaks this protocol version and is an instance this supervisor started, or an attach
    /// id (then it becomes a standby). One that does not come from the process of the instance
    /// it names ([`join_forgery`]) is not answered at all (an answer would be addressed to
    /// that instance), only logged.
    fn on_join(&mut self, join: &JoinRequest, origin: u32) -> Result<()> {
        let (k, id) = (self.current, join.header.sender);
        self.sink.record(&JoinRequest { header: Header { sender: id, ..self.header(k) }, ..*join });
        let procs = &self.procs;
        let known = self.controllers.is_known(id);
        if let Some(why) = join_forgery(join, origin, known, |id, pid| procs.owns(id, pid)) {
            let text = format!("ignored a join request for instance {id}: {why}");
            return self.emit(k, EventKind::Foreign, InstanceId::NONE, &text);
        }
        let retired = self.controllers.is_retired(id);
        let refusal = match join_answer(join.protocol_version, id, known, retired) {
            JoinAnswer::Admit => {
                self.controllers.said(id, join.text());
                None
            }
            JoinAnswer::Attach => {
                self.controllers.attach(id, join.text());
                self.procs.attach(id, origin);
                self.trust.admit(origin);
                let text = format!("controller {id} attached as a standby: {}", join.text());
                self.emit(k, EventKind::Info, id, &text)?;
                None
            }
            JoinAnswer::Refuse(reason) => Some(reason),
        };
        let answer = Admission {
            header: self.header(k),
            instance: id,
            admitted: u64::from(refusal.is_none()),
            takes_over: u64::from(id != InstanceId::FIRST_CONTROLLER),
            ..self.admission
        };
        let answer = answer.with_text(refusal.as_deref().unwrap_or_default());
        self.sink.record(&answer);
        self.ports.admissions.publish(&answer)?;
        let Some(reason) = refusal else { return Ok(()) };
        let text = format!("refused controller {id}: {reason}");
        self.summary.faults += 1;
        self.emit(k, EventKind::CommandRefused, id, &text)?;
        if id == self.controllers.active() && !self.running {
            bail!("the run's controller `{}` was refused: {reason}", join.text());
        }
        if let Some(Pending { why: Why::Requested { by, .. }, .. }) =
            self.controllers.drop_pending(id)
        {
            self.emit(k, EventKind::Info, by, &format!("refused: controller {id}: {reason}"))?;
        }
        Ok(())
    }

    /// Answers a control request with `Info` events whose subject is the requester.
    fn on_control(&mut self, request: &ControlRequest) -> Result<()> {
        let (k, by) = (self.current, request.header.sender);
        let kind = ControlKind::from_u64(request.kind);
        if kind == Some(ControlKind::List) {
            return self.list_processes(by);
        }
        if self.controllers.request_pending() {
            return self.emit(k, EventKind::Info, by, "refused: a swap is already under way");
        }
        let why = Why::Requested { by, step: k, at: Instant::now() };
        let spec = match kind {
            Some(ControlKind::Swap) => parse_law(request.text()).map(ControllerSpec::Law),
            Some(ControlKind::SwapExec) => serde_json::from_str::<ExecSpec>(request.text())
                .map(ControllerSpec::Exec)
                .map_err(|e| anyhow!("malformed exec request: {e}")),
            Some(ControlKind::SwapFmu) => serde_json::from_str::<FmuConfig>(request.text())
                .map(ControllerSpec::Fmu)
                .map_err(|e| anyhow!("malformed fmu request: {e}")),
            Some(ControlKind::SwapTo) => return self.swap_to_standby(request.text(), why),
            Some(ControlKind::List) | None => Err(anyhow!("unknown request kind {}", request.kind)),
        };
        let spec = match spec {
            Ok(spec) => spec,
            Err(e) => return self.emit(k, EventKind::Info, by, &format!("refused: {e:#}")),
        };
        let id = self.controllers.new_instance();
        if let Err(e) = spawn_controller(&mut self.procs, id, &spec) {
            return self.emit(k, EventKind::Info, by, &format!("refused: {e:#}"));
        }
        let kind = Kind::Spawned(spec);
        let text = format!("accepted: controller {id} ({}) starting", kind.describe());
        self.controllers.add_pending(Pending { instance: id, kind, due: None, why });
        self.emit(k, EventKind::Info, by, &text)
    }

    /// Makes the attached standby named by `text` (its instance id) active at the next step
    /// boundary.
    fn swap_to_standby(&mut self, text: &str, why: Why) -> Result<()> {
        let (k, by) = (
            self.current,
            match why {
                Why::Requested { by, .. } => by,
                _ => InstanceId::SUPERVISOR,
            },
        );
        let promoted = text
            .trim()
            .parse::<InstanceId>()
            .ok()
            .and_then(|id| self.controllers.promote(id, why).map(|()| id));
        let text = match promoted {
            Some(id) => format!("accepted: standby controller {id} becomes active"),
            None => {
                let standbys: Vec<String> =
                    self.controllers.standbys().map(|(id, _)| id.to_string()).collect();
                format!(
                    "refused: `{text}` is not a standby controller (standbys: [{}])",
                    standbys.join(", ")
                )
            }
        };
        self.emit(k, EventKind::Info, by, &text)
    }

    /// Answers `ballbot ps`: one event per process (role, instance, pid, state, what it is),
    /// then `end`. Published only: the answer is not part of the run's log.
    fn list_processes(&mut self, by: InstanceId) -> Result<()> {
        let mut lines = Vec::new();
        for (role, id, pid, ready) in self.procs.list() {
            let controller = (role == Role::Controller).then(|| {
                let c = &self.controllers;
                if id == c.active() {
                    Serving::Active
                } else if c.is_retired(id) {
                    Serving::Retiring
                } else if c.standbys().any(|(s, _)| *s == id) {
                    Serving::Standby
                } else {
                    Serving::Other
                }
            });
            let state = process_state(controller, ready);
            let what = match role {
                Role::Controller => self.controllers.listed(id),
                _ => String::new(),
            };
            lines.push(format!("{}\t{id}\t{pid}\t{state}\t{what}", role.name()));
        }
        lines.push("end".to_owned());
        for line in lines {
            let e = event(self.current, self.period, EventKind::Info, by, &line);
            self.ports.events_out.publish(&e)?;
        }
        Ok(())
    }

    /// Drops requested swaps whose process did not get ready within the start-up deadline.
    pub(super) fn expire_requests(&mut self, k: u64) -> Result<()> {
        let stuck: Vec<InstanceId> = self
            .controllers
            .undue()
            .filter(|id| {
                !self.procs.is_ready(*id)
                    && self.procs.age(*id).is_some_and(|a| a > self.startup_deadline)
            })
            .collect();
        for id in stuck {
            self.procs.kill(id);
            if let Some(Pending { kind, why: Why::Requested { by, .. }, .. }) =
                self.controllers.drop_pending(id)
            {
                let text = format!(
                    "refused: swap to {} failed, controller {id} not ready within {:?}",
                    kind.describe(),
                    self.startup_deadline
                );
                self.emit(k, EventKind::Info, by, &text)?;
            }
        }
        Ok(())
    }
}

/// The answer to a controller's join request (one that comes from the process of the instance
/// it names).
#[derive(Debug, PartialEq)]
enum JoinAnswer {
    /// An instance this run started: admitted.
    Admit,
    /// An attach id the run does not know yet: admitted as a standby.
    Attach,
    /// Refused, for this reason.
    Refuse(String),
}

/// The answer to instance `id` speaking protocol `version`, `known` to the run and `retired` or
/// not: a protocol version other than [`PROTOCOL_VERSION`] is refused first; then an instance
/// the run started and still runs is admitted, a new attach id attached, anything else refused.
fn join_answer(version: u64, id: InstanceId, known: bool, retired: bool) -> JoinAnswer {
    if version != PROTOCOL_VERSION {
        JoinAnswer::Refuse(format!(
            "it speaks controller protocol version {version}, this run speaks version \
             {PROTOCOL_VERSION}"
        ))
    } else if known && !retired {
        JoinAnswer::Admit
    } else if id.is_attached() && !known {
        JoinAnswer::Attach
    } else {
        JoinAnswer::Refuse(format!(
            "instance {id} was neither started by this run nor an attach id"
        ))
    }
}

/// What a controller process is to the run, for `ballbot ps`.
#[derive(Clone, Copy, Debug)]
enum Serving {
    /// The active controller.
    Active,
    /// Swapped out, stopping.
    Retiring,
    /// An attached standby.
    Standby,
    /// Starting or ready for a swap or a restart not yet due.
    Other,
}

/// The state `ballbot ps` shows of a process: a component's (`controller` `None`) running once
/// ready; a controller's what it is to the run, or, for one not active, retiring nor a standby,
/// whether it is ready yet.
fn process_state(controller: Option<Serving>, ready: bool) -> &'static str {
    match controller {
        Some(Serving::Active) => "active",
        Some(Serving::Retiring) => "retiring",
        Some(Serving::Standby) => "standby",
        None if ready => "running",
        Some(Serving::Other) if ready => "ready",
        None | Some(Serving::Other) => "starting",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_join_is_refused_for_another_protocol_version_first_then_admitted_or_attached() {
        let (started, attach) = (InstanceId::controller(3), InstanceId::attached(4242));
        let other = PROTOCOL_VERSION + 1;
        let refused = |a: JoinAnswer| matches!(a, JoinAnswer::Refuse(_));
        assert!(refused(join_answer(other, started, true, false)), "even a started instance");
        let JoinAnswer::Refuse(why) = join_answer(other, attach, false, false) else { panic!() };
        assert!(why.contains(&format!("version {other}, this run speaks version")), "{why}");
        let v = PROTOCOL_VERSION;
        assert_eq!(join_answer(v, started, true, false), JoinAnswer::Admit);
        assert!(refused(join_answer(v, started, true, true)), "retired: no way back");
        assert!(refused(join_answer(v, started, false, false)), "not started by this run");
        assert_eq!(join_answer(v, attach, false, false), JoinAnswer::Attach);
        assert_eq!(join_answer(v, attach, true, false), JoinAnswer::Admit, "attached before");
        assert!(refused(join_answer(v, attach, true, true)), "a retired standby");
    }

    #[test]
    fn ps_shows_a_components_readiness_and_what_a_controller_is_to_the_run() {
        assert_eq!(process_state(None, false), "starting");
        assert_eq!(process_state(None, true), "running");
        assert_eq!(process_state(Some(Serving::Active), false), "active");
        assert_eq!(process_state(Some(Serving::Retiring), true), "retiring");
        assert_eq!(process_state(Some(Serving::Standby), true), "standby");
        assert_eq!(process_state(Some(Serving::Other), true), "ready");
        assert_eq!(process_state(Some(Serving::Other), false), "starting");
    }
}
