//! Which processes belong to a run, whether they are alive (iceoryx2's process monitoring
//! sees a SIGKILLed process as dead at once), and which of them is the run's supervisor.

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

use iceoryx2::identifiers::UniqueNodeId;

use crate::bus::{SUPERVISOR_PID_ENV, SUPERVISOR_ROLE};
use crate::error::{BusError, ipc};
use crate::run_id::RunId;

/// One process's node in a run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    /// The role it joined with (see [`Bus::open`](crate::Bus::open)).
    pub role: String,
    /// Whether its process is alive; a dead one awaits
    /// [`cleanup_stale_nodes`](crate::cleanup_stale_nodes).
    pub alive: bool,
    /// Its process id (0 if iceoryx2 cannot tell).
    pub pid: u32,
}

/// Calls `f` with the role, liveness and node id of every node of run `run`.
fn each_node(run: &RunId, mut f: impl FnMut(&str, bool, &UniqueNodeId)) -> Result<(), BusError> {
    crate::bus::quiet_iceoryx2();
    let prefix = run.scoped("");
    Node::<ipc::Service>::list(crate::iceoryx2_config(), |state| {
        let (view, alive, id) = match &state {
            NodeState::Alive(view) => (view.details(), true, view.id()),
            NodeState::Dead(view) => (view.details(), false, view.id()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue;
            }
        };
        if let Some(role) = view.as_ref().and_then(|d| d.name().as_str().strip_prefix(&prefix)) {
            f(role, alive, id);
        }
        CallbackProgression::Continue
    })
    .map_err(ipc("list nodes", &prefix))
}

/// The process id of node `id` (0 if iceoryx2 cannot tell).
fn pid_of(id: &UniqueNodeId) -> u32 {
    id.pid::<ipc::Service>().map_or(0, |p| p.value() as u32)
}

/// The nodes of run `run`, alive or dead, in no particular order.
pub fn members(run: &RunId) -> Result<Vec<Member>, BusError> {
    let mut found = Vec::new();
    each_node(run, |role, alive, id| {
        found.push(Member { role: role.to_owned(), alive, pid: pid_of(id) });
    })?;
    Ok(found)
}

/// Whether process `pid` has a live node of run `run` joined as `role`.
pub fn has_live_node(run: &RunId, role: &str, pid: u32) -> Result<bool, BusError> {
    let mut found = false;
    each_node(run, |r, alive, id| found |= alive && r == role && pid_of(id) == pid)?;
    Ok(found)
}

/// The run's supervisor process as a process that joins the run finds it, the first that has
/// a live supervisor node of the run: the pid in [`SUPERVISOR_PID_ENV`] (which the supervisor
/// sets for the processes it starts), the pid a generated run id begins with
/// ([`RunId::generated_by`]), and else the process of the oldest live supervisor node (a
/// second one, someone else's, came later). Its doorbell page is the run's
/// ([`Doorbells`](crate::Doorbells)), and the run lives as long as it does.
pub fn supervisor_of(run: &RunId) -> Result<u32, BusError> {
    let from_env = std::env::var(SUPERVISOR_PID_ENV).ok().and_then(|p| p.trim().parse().ok());
    for pid in [from_env, run.generated_by()].into_iter().flatten() {
        if has_live_node(run, SUPERVISOR_ROLE, pid)? {
            return Ok(pid);
        }
    }
    let mut oldest: Option<(std::time::Duration, u32)> = None;
    each_node(run, |role, alive, id| {
        let created = id.creation_time::<ipc::Service>().map(|t| t.as_duration());
        if let (true, true, Ok(created)) = (alive, role == SUPERVISOR_ROLE, created)
            && oldest.is_none_or(|(o, _)| created < o)
        {
            oldest = Some((created, pid_of(id)));
        }
    })?;
    oldest.map(|(_, pid)| pid).ok_or_else(|| BusError::NoSupervisor { run: run.clone() })
}
