//! A controller on another host: the lockstep's step across the network, over zenoh.
//!
//! The run's own processes meet in shared memory and wake each other with futexes in a page of
//! it, which cannot cross hosts. So a remote controller joins at the controller protocol's
//! level instead: on the supervisor's host a proxy controller joins the run as any local one
//! does and, through a [`Listener`] and its [`Peer`], sends each step's [`Input`] to the remote
//! and its [`Output`] back; on the controller's host a [`Remote`] answers them with the user's
//! control law. Numbers cross as their bits ([`wire`]), so the controller computes the same
//! command as it would locally; every message carries an HMAC-SHA256 tag with the run's
//! [`RunKey`] over the run id, the kind, the session, the step and the payload.

pub mod io;
pub mod key;
pub mod listener;
pub mod remote;
pub mod transport;
pub mod wire;

pub use io::{Input, Limits, Output};
pub use key::{KEY_ENV, KeyError, RunKey};
pub use listener::{LinkError, Listener, Peer, Refusal};
pub use remote::{Remote, RemoteError};
pub use transport::TransportError;
