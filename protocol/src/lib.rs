//! The controller protocol: bring your own controller to a ballbot run.
//!
//! A controller is a separate process of the lockstep. Every step `k` it receives an
//! [`Input`] (the estimate, the reference with its derivatives and feedforward, the torque
//! applied over the last interval, the run's period and limits) and answers an [`Output`]
//! (virtual torques and a flags word). This crate is all an external controller needs: it
//! depends on the bus (iceoryx2 shared memory) and the `controller` crate (the run's `[safety]`
//! filter, [`safety`]) and nothing of the supervisor, Rerun or MCAP.
//!
//! The protocol is versioned ([`PROTOCOL_VERSION`]): a controller announces the version it
//! was written for when it joins, and the supervisor refuses any other, naming both.
//!
//! ```no_run
//! use protocol::{Controller, Input, Join, Output, serve};
//!
//! /// Holds the yaw at its reference with a PD law (and leaves the tilts alone).
//! struct YawHold;
//!
//! impl Controller for YawHold {
//!     type Error = std::convert::Infallible;
//!     fn step(&mut self, input: &Input) -> Result<Output, Self::Error> {
//!         let (e, r) = (&input.estimate, &input.reference);
//!         let tau_z = -(e.q[4] - r.q[4]) - 0.1 * (e.dq[4] - r.dq[4]);
//!         Ok(Output::torques([0.0, 0.0, tau_z]))
//!     }
//! }
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // `--run <run-id>` attaches to a live run; started by the supervisor, the environment says.
//! let join = Join::from_args_or_env(std::env::args().skip(1), "yaw-hold")?;
//! serve(&mut YawHold, &join)?;
//! # Ok(())
//! # }
//! ```

pub mod join;
pub mod safety;
pub mod serve;
pub mod session;

pub use bus::samples::{InstanceId, PROTOCOL_VERSION};
pub use join::{CPU_ENV, INSTANCE_ENV, Join, JoinError, RUN_ENV, SUPERVISOR_ENV};
/// What a controller receives and answers (crate `link`, which carries them across hosts).
pub use link::io;
pub use link::{Input, Limits, Output};
pub use serve::{Controller, ServeError, serve};
pub use session::Session;
