//! Whose a join request or a component's event really is: the process iceoryx2 records for
//! the node that published it ([`bus::Subscriber::drain_from`]), checked against the instance
//! the sample names, so that no sample makes the supervisor admit, mark ready or end any
//! process but its publisher's own (see `docs/architecture.md`, "Trust model").

use bus::samples::{Event, EventKind, InstanceId, JoinRequest};

/// Why the join request `join`, published from process `origin`, does not come from the
/// instance it names, if it does not. An instance of the run (`known`) joins from its own
/// process (`owns`); an attach id must be [`InstanceId::attached`] of the publisher's pid,
/// which the request must name. Other requests are left to the admission's rules.
pub fn join_forgery(
    join: &JoinRequest,
    origin: u32,
    known: bool,
    owns: impl Fn(InstanceId, u32) -> bool,
) -> Option<String> {
    let id = join.header.sender;
    if known {
        return (!owns(id, origin))
            .then(|| format!("published by pid {origin}, not by instance {id}'s process"));
    }
    if !id.is_attached() {
        return None;
    }
    if origin <= 1 {
        Some("iceoryx2 records no process for its publisher".to_owned())
    } else if join.pid != u64::from(origin) {
        Some(format!("it names pid {}, but it was published by pid {origin}", join.pid))
    } else if id != InstanceId::attached(origin) {
        Some(format!("a controller of pid {origin} attaches as {}", InstanceId::attached(origin)))
    } else {
        None
    }
}

/// Why event `e`, published from process `origin`, may not act on the instance it is about,
/// if it may not. A `ComponentStart` marks an instance ready and a `ComponentFault` ends it:
/// such an event must be about its own sender, an instance of the run (`known`), and that
/// instance, if it is `running`, must be the publisher's (`owns`; one that has ended is acted
/// on no more, and its last report is logged as it came). Every other event only goes into
/// the log.
pub fn event_forgery(
    e: &Event,
    origin: u32,
    known: impl Fn(InstanceId) -> bool,
    running: impl Fn(InstanceId) -> bool,
    owns: impl Fn(InstanceId, u32) -> bool,
) -> Option<String> {
    let acts = [EventKind::ComponentStart, EventKind::ComponentFault];
    let Some(kind) = acts.into_iter().find(|k| *k as u64 == e.kind) else { return None };
    let (sender, about) = (e.header.sender, e.subject);
    let forged = sender != about || !known(about) || (running(about) && !owns(about, origin));
    forged.then(|| {
        format!(
            "ignored a {kind:?} event about instance {about} (sender {sender}) from pid \
             {origin}: not that instance's process"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::samples::Header;

    const CHILD: u32 = 4000;

    fn join(sender: InstanceId, pid: u64) -> JoinRequest {
        JoinRequest::new(Header { sender, ..Header::default() }, 1, pid, "test")
    }

    /// Instance 101 is the child `CHILD`; attached(77) is process 77.
    fn owns(id: InstanceId, pid: u32) -> bool {
        (id == InstanceId::controller(1) && pid == CHILD)
            || (id == InstanceId::attached(77) && pid == 77)
    }

    #[test]
    fn a_join_names_its_publishers_own_instance_and_pid() {
        let started = InstanceId::controller(1);
        assert_eq!(join_forgery(&join(started, 0), CHILD, true, owns), None);
        let forged = join_forgery(&join(started, u64::from(CHILD)), 999, true, owns).unwrap();
        assert!(forged.contains("published by pid 999"), "{forged}");
        let me = 5000;
        assert_eq!(join_forgery(&join(InstanceId::attached(me), 5000), me, false, owns), None);
        let cases = [
            (InstanceId::attached(4242), 4242, "names pid 4242"),
            (InstanceId::attached(0), 0, "names pid 0"),
            (InstanceId::attached(u32::MAX), u64::from(u32::MAX), "names pid 4294967295"),
            (InstanceId::attached(4242), u64::from(me), "attaches as"),
        ];
        for (id, pid, why) in cases {
            let forged = join_forgery(&join(id, pid), me, false, owns).expect("forged");
            assert!(forged.contains(why), "{id} {pid}: {forged}");
        }
        let nobody = join_forgery(&join(InstanceId::attached(0), 0), 0, false, owns).unwrap();
        assert!(nobody.contains("no process"), "{nobody}");
        assert_eq!(join_forgery(&join(InstanceId(7), 7), me, false, owns), None, "not attach");
    }

    #[test]
    fn an_event_acts_only_on_its_publishers_own_running_instance() {
        let event = |kind: EventKind, sender: InstanceId, subject: InstanceId| {
            Event::new(Header { sender, ..Header::default() }, kind, subject, "x")
        };
        let (started, first, ended) =
            (InstanceId::controller(1), InstanceId(100), InstanceId::controller(2));
        let known = |id: InstanceId| [started, first, ended].contains(&id);
        let running = |id: InstanceId| id == started || id == first;
        let forgery = |e: &Event| event_forgery(e, CHILD, known, running, owns);
        for kind in [EventKind::ComponentStart, EventKind::ComponentFault] {
            assert_eq!(forgery(&event(kind, started, started)), None);
            let forged = forgery(&event(kind, first, first)).expect("another instance's");
            assert!(forged.contains("about instance 100") && forged.contains("pid 4000"));
            assert!(forgery(&event(kind, started, first)).is_some(), "about another instance");
            let stranger = InstanceId::attached(4242);
            assert!(forgery(&event(kind, stranger, stranger)).is_some(), "not of the run");
            assert_eq!(forgery(&event(kind, ended, ended)), None, "ended: logged as it came");
        }
        assert_eq!(forgery(&event(EventKind::Info, first, first)), None, "only logged");
    }
}
