//! The errors of the bus: bad names given by the caller, doorbell pages that are missing,
//! unusable or refused, and iceoryx2 failures with what was being done and on which service.

use std::fmt::Debug;
use std::path::PathBuf;

use crate::run_id::RunId;

/// Everything that can go wrong on the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// A run id that cannot be used in service names.
    #[error("invalid run id {id:?}: {reason}")]
    InvalidRunId {
        /// The rejected run id.
        id: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A node role that cannot be used in node names.
    #[error("invalid node role {role:?}: {reason}")]
    InvalidRole {
        /// The rejected role.
        role: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A doorbell page (see `bells`) could not be used.
    #[error("could not {action} the doorbell page {}: {source}", path.display())]
    Doorbell {
        /// What was tried.
        action: &'static str,
        /// The page's path (`/dev/shm/ballbot.<run_id>.<token>.bells`).
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// A doorbell page that is not this user's own page of the right size (see `bells`),
    /// refused before it is mapped.
    #[error("refusing the doorbell page {}: {problem}", path.display())]
    BadPage {
        /// The page's path.
        path: PathBuf,
        /// What is wrong with it (its owner, its size, ...).
        problem: String,
    },
    /// No doorbell page of the run exists: the run has no supervisor (of this user).
    #[error(
        "run `{run}` has no doorbell page of this user in /dev/shm (is its supervisor running, \
         as this user?)"
    )]
    NoPage {
        /// The run.
        run: RunId,
    },
    /// No live supervisor node of the run exists.
    #[error("run `{run}` has no live supervisor (it ended, or the run id is wrong)")]
    NoSupervisor {
        /// The run.
        run: RunId,
    },
    /// A waiter was given no source to wait on.
    #[error("a waiter needs at least one source")]
    NoSources,
    /// A waiter was given sources of different runs.
    #[error("a waiter's sources must all belong to one run")]
    MixedRuns,
    /// An iceoryx2 call failed.
    #[error("iceoryx2 could not {action} ({target}): {detail}")]
    Ipc {
        /// What was being done, e.g. `open service`.
        action: &'static str,
        /// The service, port or node concerned.
        target: String,
        /// iceoryx2's own error value.
        detail: String,
    },
}

/// Maps an iceoryx2 error value to [`BusError::Ipc`] for `action` on `target`. The map is
/// built on every send and receive, so it copies `target` only when there is an error (a copy
/// each time was two allocations a published sample and one a received one).
pub(crate) fn ipc<E: Debug>(action: &'static str, target: &str) -> impl FnOnce(E) -> BusError {
    move |e| BusError::Ipc { action, target: target.to_owned(), detail: format!("{e:?}") }
}
