//! [`Bus`]: one process's membership in one run: its iceoryx2 node (named
//! `ballbot/<run_id>/<role>`), its instance id, and the factory of its ports.

use std::sync::{Arc, Once};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;

use crate::bells::Doorbells;
use crate::error::{BusError, ipc};
use crate::members::{has_live_node, supervisor_of};
use crate::ports::{Publisher, Subscriber};
use crate::run_id::RunId;
use crate::topic::Sample;
use crate::trust::Trust;
use samples::InstanceId;

/// Role name of the supervisor's node; nodes exit when their run's supervisor process has no
/// live node of this role any more.
pub const SUPERVISOR_ROLE: &str = "supervisor";

/// Environment variable with the run's supervisor's process id, set by the supervisor for the
/// processes it starts (see [`supervisor_of`]).
pub const SUPERVISOR_PID_ENV: &str = "BALLBOT_SUPERVISOR_PID";

/// Sets iceoryx2's own log to errors only, unless `IOX2_LOG_LEVEL` says otherwise, before its
/// first use in this process (which would otherwise warn that no config file was loaded).
pub fn quiet_iceoryx2() {
    static LOG_LEVEL: Once = Once::new();
    LOG_LEVEL.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

/// Longest accepted role name.
pub const MAX_ROLE_LEN: usize = 32;

/// A process's connection to the services of one run.
#[derive(Debug)]
pub struct Bus {
    trust: Option<Arc<Trust>>,
    /// The run's supervisor process (this one's, for the supervisor).
    supervisor: u32,
    node: Node<ipc::Service>,
    bells: Arc<Doorbells>,
    run: RunId,
    role: String,
    instance: InstanceId,
}

impl Bus {
    /// Joins run `run` as `role` (1 to [`MAX_ROLE_LEN`] of `a-z`, `0-9`, `-`, `_`; e.g. `plant`,
    /// or [`SUPERVISOR_ROLE`]) with instance id `instance` (unique per process start within
    /// the run; the node loop stamps it into every sample's header).
    ///
    /// The supervisor's bus creates the run's doorbell page; any other finds the run's
    /// supervisor process ([`supervisor_of`]; [`BusError::NoSupervisor`] if there is none) and
    /// takes the page that process created (see [`crate::bells`]: from
    /// [`PAGE_ENV`](crate::bells::PAGE_ENV), or in `/dev/shm`), failing with
    /// [`BusError::NoPage`] if it has none yet.
    ///
    /// iceoryx2's own log is set to errors only unless `IOX2_LOG_LEVEL` says otherwise.
    pub fn open(run: &RunId, role: &str, instance: InstanceId) -> Result<Self, BusError> {
        validate_role(role)?;
        quiet_iceoryx2();
        let node_name = run.scoped(role);
        let name = NodeName::new(&node_name).map_err(ipc("name a node", &node_name))?;
        let node = NodeBuilder::new()
            .config(crate::iceoryx2_config())
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(ipc("create node", &node_name))?;
        // The node first, the page second: `cleanup_stale_nodes` relies on it (a page it
        // sees belongs to a run whose supervisor node exists already).
        let (bells, supervisor) = if role == SUPERVISOR_ROLE {
            (Doorbells::create(run)?, std::process::id())
        } else {
            let supervisor = supervisor_of(run)?;
            (Doorbells::find(run, supervisor)?, supervisor)
        };
        let (bells, run, role) = (Arc::new(bells), run.clone(), role.to_owned());
        Ok(Self { trust: None, supervisor, node, bells, run, role, instance })
    }

    /// The run this bus belongs to.
    pub fn run_id(&self) -> &RunId {
        &self.run
    }

    /// This process's role.
    pub fn role(&self) -> &str {
        &self.role
    }

    /// This process's instance id.
    pub fn instance(&self) -> InstanceId {
        self.instance
    }

    /// The run's doorbell page that this bus's ports ring and sleep on.
    pub fn doorbells(&self) -> &Doorbells {
        &self.bells
    }

    /// A publisher on `T`'s topic of this run.
    pub fn publisher<T: Sample>(&self) -> Result<Publisher<T>, BusError> {
        Publisher::create(&self.node, &self.bells, &self.run.scoped(T::TOPIC.name()))
    }

    /// A subscriber to `T`'s topic of this run. It receives what is published after its
    /// creation (there is no history), so create it before the first sample is due; with a
    /// [`Trust`] (see [`Bus::trusting`]) it takes only the samples of allowed publishers.
    pub fn subscriber<T: Sample>(&self) -> Result<Subscriber<T>, BusError> {
        let name = self.run.scoped(T::TOPIC.name());
        Subscriber::create(&self.node, &self.bells, &name, self.trust.clone())
    }

    /// From now on, subscribers take only the samples of publishers that `trust` allows.
    pub fn trusting(mut self, trust: Arc<Trust>) -> Self {
        self.trust = Some(trust);
        self
    }

    /// The trust its subscribers apply, if any.
    pub fn trust(&self) -> Option<&Arc<Trust>> {
        self.trust.as_ref()
    }

    /// The run's supervisor process, whose page this bus uses.
    pub fn supervisor(&self) -> u32 {
        self.supervisor
    }

    /// Whether the run's supervisor process (that one, not any node named after its role) still
    /// has its live supervisor node.
    pub fn supervisor_alive(&self) -> Result<bool, BusError> {
        has_live_node(&self.run, SUPERVISOR_ROLE, self.supervisor)
    }
}

impl Drop for Bus {
    /// The supervisor's bus removes the run's doorbell page when it leaves (the run is over;
    /// processes still in it keep their mapping).
    fn drop(&mut self) {
        if self.role == SUPERVISOR_ROLE {
            let _ = self.bells.remove();
        }
    }
}

fn validate_role(role: &str) -> Result<(), BusError> {
    let reason = if role.is_empty() {
        Some("it is empty")
    } else if role.len() > MAX_ROLE_LEN {
        Some("it is longer than 32 bytes")
    } else if !role
        .bytes()
        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_')
    {
        Some("only a-z, 0-9, '-' and '_' are allowed")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(BusError::InvalidRole { role: role.to_owned(), reason }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_are_validated() {
        assert!(validate_role("controller-2").is_ok());
        for bad in ["", "Plant", "a/b", "a b", &"x".repeat(33)] {
            assert!(matches!(validate_role(bad), Err(BusError::InvalidRole { .. })), "{bad:?}");
        }
    }
}
