//! Which processes belong to a run, and whether they are alive (iceoryx2's process monitoring
//! sees a SIGKILLed process as dead at once).

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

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

/// The nodes of run `run`, alive or dead, in no particular order.
pub fn members(run: &RunId) -> Result<Vec<Member>, BusError> {
    crate::bus::quiet_iceoryx2();
    let prefix = run.scoped("");
    let mut found = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        let (view, alive, id) = match &state {
            NodeState::Alive(view) => (view.details(), true, view.id()),
            NodeState::Dead(view) => (view.details(), false, view.id()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue;
            }
        };
        if let Some(role) = view.as_ref().and_then(|d| d.name().as_str().strip_prefix(&prefix)) {
            let pid = id.pid::<ipc::Service>().map_or(0, |p| p.value() as u32);
            found.push(Member { role: role.to_owned(), alive, pid });
        }
        CallbackProgression::Continue
    })
    .map_err(ipc("list nodes", &prefix))?;
    Ok(found)
}
