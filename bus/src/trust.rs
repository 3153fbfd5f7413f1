//! Who may publish on each topic of a run, checked on receipt from iceoryx2's own record of
//! every sample's publisher (its node, and that node's process), not from the sample's
//! self-declared `sender`.
//!
//! The rule ([`Trust::allows`]): a topic has the role that publishes it ([`publishers`]);
//! the publisher's node must be named `ballbot/<run>/<role>`, and its process must be the
//! run's supervisor (for the supervisor's topics) or a process the supervisor started (its
//! descendant, through wrappers such as `sh -c`) or admitted (an attached controller). A
//! process of another user cannot open the run's shared memory at all; a process of the same
//! user that is not one of these can publish (shared memory cannot be protected from its own
//! user), but every sample it sends is dropped before it reaches a component, counted, and
//! reported as a [`Foreign`] publisher.

use std::sync::{Arc, Mutex};

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

use crate::bus::SUPERVISOR_ROLE;
use crate::process::descends_from;
use crate::run_id::RunId;
use crate::topic::Topic;

/// Who may publish on a topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Publishers {
    /// The processes of one role (`supervisor`: the supervisor itself).
    Role(&'static str),
    /// Any process of the run: the supervisor, and those it started or admitted.
    Members,
    /// Anyone: requests to the supervisor, which it answers on its own terms.
    Anyone,
}

/// Who may publish on `topic`.
pub fn publishers(topic: Topic) -> Publishers {
    match topic {
        Topic::Go | Topic::Stop | Topic::Timing | Topic::Admission => {
            Publishers::Role(SUPERVISOR_ROLE)
        }
        Topic::Tick | Topic::Measurement | Topic::Truth => Publishers::Role("plant"),
        Topic::Estimate => Publishers::Role("estimator"),
        Topic::Reference | Topic::PlannerTiming => Publishers::Role("planner"),
        Topic::Command => Publishers::Role("controller"),
        Topic::Event => Publishers::Members,
        Topic::Control | Topic::Join => Publishers::Anyone,
    }
}

/// Who may publish on the topics of one run, as one process of it sees it.
#[derive(Debug)]
pub struct Trust {
    run: RunId,
    supervisor: u32,
    admitted: Mutex<Vec<u32>>,
}

/// A publisher whose samples were refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Foreign {
    /// The topic it published on.
    pub topic: Topic,
    /// Its process id (0 if iceoryx2 no longer knows it).
    pub pid: u32,
    /// Its node's name (empty if unknown).
    pub node: String,
}

impl Foreign {
    /// `refused /tick from pid 4242 (node ballbot/run/plant): not the run's supervisor`.
    pub fn describe(&self) -> String {
        let who = match publishers(self.topic) {
            Publishers::Role(SUPERVISOR_ROLE) => "the run's supervisor".to_owned(),
            Publishers::Role(role) => format!("a {role} the run's supervisor started"),
            Publishers::Members | Publishers::Anyone => "a process of the run".to_owned(),
        };
        format!(
            "refused {} from pid {} (node {}): not {who}",
            self.topic.log_channel(),
            self.pid,
            if self.node.is_empty() { "?" } else { &self.node }
        )
    }
}

impl Trust {
    /// The trust of run `run`, whose supervisor is process `supervisor`.
    pub fn new(run: &RunId, supervisor: u32) -> Arc<Self> {
        Arc::new(Self { run: run.clone(), supervisor, admitted: Mutex::new(Vec::new()) })
    }

    /// The supervisor's process id.
    pub fn supervisor(&self) -> u32 {
        self.supervisor
    }

    /// Admits process `pid` (an attached controller) as if the supervisor had started it
    /// (once; pid 0, which stands for an unknown process, never).
    pub fn admit(&self, pid: u32) {
        let mut admitted = self.admitted.lock().unwrap_or_else(|p| p.into_inner());
        if pid != 0 && !admitted.contains(&pid) {
            admitted.push(pid);
        }
    }

    /// Whether a publisher in process `pid` whose node is named `node` may publish on `topic`.
    pub fn allows(&self, topic: Topic, pid: u32, node: &str) -> bool {
        let member = || {
            pid == self.supervisor
                || descends_from(pid, self.supervisor)
                || self.admitted.lock().unwrap_or_else(|p| p.into_inner()).contains(&pid)
        };
        match publishers(topic) {
            Publishers::Anyone => true,
            Publishers::Members => node.starts_with(&self.run.scoped("")) && member(),
            Publishers::Role(role) if node != self.run.scoped(role) => false,
            Publishers::Role(SUPERVISOR_ROLE) => pid == self.supervisor,
            Publishers::Role(_) => pid != self.supervisor && member(),
        }
    }
}

/// The process id and node name of the node `id`, from iceoryx2's node list.
pub(crate) fn node_of(id: &iceoryx2::identifiers::UniqueNodeId) -> (u32, String) {
    let pid = id.pid::<ipc::Service>().map_or(0, |p| p.value() as u32);
    let mut name = String::new();
    let _ = Node::<ipc::Service>::list(crate::iceoryx2_config(), |state| {
        let view = match &state {
            NodeState::Alive(view) => view.details().as_ref().map(|d| (view.id(), d)),
            NodeState::Dead(view) => view.details().as_ref().map(|d| (view.id(), d)),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => None,
        };
        match view {
            Some((node, details)) if node == id => {
                name = details.name().as_str().to_owned();
                CallbackProgression::Stop
            }
            _ => CallbackProgression::Continue,
        }
    });
    (pid, name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::parent;

    #[test]
    fn only_the_expected_role_from_the_expected_process_may_publish() {
        let run = RunId::new("trust-test").unwrap();
        let me = std::process::id();
        let up = parent(me).expect("a parent");
        // This test process plays a component whose supervisor is its parent.
        let trust = Trust::new(&run, up);
        assert!(trust.allows(Topic::Go, up, &run.scoped("supervisor")));
        assert!(!trust.allows(Topic::Go, me, &run.scoped("supervisor")), "not the supervisor");
        assert!(!trust.allows(Topic::Go, up, &run.scoped("plant")), "wrong node");
        assert!(!trust.allows(Topic::Tick, up, &run.scoped("supervisor")), "the plant's topic");
        let other = RunId::new("trust-other").unwrap();
        assert!(!trust.allows(Topic::Go, up, &other.scoped("supervisor")), "other run");
        // As its own supervisor, this process's children may publish; it itself may not.
        let trust = Trust::new(&run, me);
        let child = std::process::Command::new("sleep").arg("5").spawn().unwrap();
        let wrapped =
            std::process::Command::new("sh").args(["-c", "sleep 5; true"]).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(100));
        let grandchild = std::fs::read_dir("/proc")
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
            .find(|p| parent(*p) == Some(wrapped.id()))
            .expect("sh started sleep");
        assert!(trust.allows(Topic::Command, grandchild, &run.scoped("controller")), "wrapped");
        assert!(trust.allows(Topic::Truth, child.id(), &run.scoped("plant")));
        assert!(!trust.allows(Topic::Truth, child.id(), &run.scoped("estimator")));
        assert!(!trust.allows(Topic::Estimate, up, &run.scoped("estimator")), "not a child");
        trust.admit(up);
        assert!(trust.allows(Topic::Command, up, &run.scoped("controller")), "admitted");
        assert!(trust.allows(Topic::Control, 1, "anything"), "requests come from anyone");
        assert!(trust.allows(Topic::Event, child.id(), &run.scoped("plant")));
        assert!(!trust.allows(Topic::Event, 1, &run.scoped("plant")), "init is not a member");
        for mut process in [child, wrapped] {
            let _ = process.kill();
            let _ = process.wait();
        }
    }
}
