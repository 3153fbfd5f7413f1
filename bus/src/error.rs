//! The errors of the bus: bad names given by the caller, and iceoryx2 failures with what was
//! being done and on which service.

use std::fmt::Debug;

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
    #[error("could not {action} the doorbell page {page}: {source}")]
    Doorbell {
        /// What was tried.
        action: &'static str,
        /// The page's file name in `/dev/shm`.
        page: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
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

/// Maps an iceoryx2 error value to [`BusError::Ipc`] for `action` on `target`.
pub(crate) fn ipc<E: Debug>(action: &'static str, target: &str) -> impl FnOnce(E) -> BusError {
    let target = target.to_owned();
    move |e| BusError::Ipc { action, target, detail: format!("{e:?}") }
}
