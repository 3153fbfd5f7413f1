//! The transport of a run: per-run service names, zero-copy publishers and subscribers of the
//! sample types (crate `samples`), doorbells, trust, and the generic iceoryx2 node loop that
//! turns any component's `step` into a process.
//!
//! - [`RunId`] namespaces every service (`ballbot/<run_id>/<topic>`, one per [`Topic`]) and
//!   node (`ballbot/<run_id>/<role>`), so two runs never see each other.
//! - [`Bus`] is a process's membership in a run; it makes [`Publisher`]s (zero-copy send, then
//!   a ring of the run's [`Doorbells`] for the topic) and [`Subscriber`]s (which a [`Waiter`]
//!   sleeps on: a futex, see [`bells`]).
//! - [`run_node`] runs a [`Component`] in lockstep: all inputs of step k, step, publish;
//!   [`run_ahead`] runs a [`Lookahead`] component ahead of the lockstep.
//! - [`cleanup_stale_nodes`] removes what SIGKILLed processes left behind (iceoryx2 resources
//!   and this user's doorbell pages).
//!
//! ```no_run
//! use bus::samples::{Command, Estimate, InstanceId, Reference};
//! use bus::{Bus, Component, RunId, run_node};
//!
//! struct Controller;
//!
//! impl Component for Controller {
//!     type Inputs = (Estimate, Reference);
//!     type Outputs = (Command,);
//!     type Error = std::convert::Infallible;
//!     fn step(&mut self, (est, r): (Estimate, Reference)) -> Result<(Command,), Self::Error> {
//!         let tau_v = [0.0, 0.0, -(est.q[4] - r.q[4])];
//!         Ok((Command { tau_v, ..Command::default() },))
//!     }
//! }
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let bus = Bus::open(&RunId::new("demo")?, "controller", InstanceId::FIRST_CONTROLLER)?;
//! let exit = run_node(&bus, &mut Controller)?; // Stopped, Terminated or SupervisorGone
//! # Ok(())
//! # }
//! ```

pub mod affinity;
pub mod bells;
pub mod bus;
pub mod cleanup;
pub mod config;
pub mod error;
pub mod members;
pub mod node;
pub mod page_guard;
pub mod ports;
pub mod process;
pub mod run_id;
pub mod trust;
pub mod waiter;

/// The sample types (crate `samples`, with `zero-copy`), under the names the bus had for them.
pub use ::samples;
pub use ::samples::{any, step_buffer, topic};

pub use any::AnySample;
pub use bells::Doorbells;
pub use bus::{Bus, SUPERVISOR_PID_ENV, SUPERVISOR_ROLE};
pub use cleanup::{CleanupReport, SkippedPage, cleanup_stale_nodes};
pub use config::{ICEORYX2_ROOT, iceoryx2_config};
pub use error::BusError;
pub use members::{Member, members, supervisor_of};
pub use node::{
    Component, Inputs, LIVENESS_PERIOD, Lookahead, NodeError, NodeExit, Outputs, run_ahead,
    run_node, run_node_with, step_stamped,
};
pub use ports::{Publisher, Subscriber, Wakeable, qos};
pub use run_id::RunId;
pub use topic::{Sample, Topic};
pub use trust::{Foreign, Trust};
pub use waiter::{Waiter, Wake, termination_requested, with_waiter};
