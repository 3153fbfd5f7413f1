//! The plant process's input of a step as the node loop sees it ([`bus::Inputs`]): the
//! supervisor's [`Go`] and the controllers' commands, arbitrated by [`Arbiter`].

use std::sync::Arc;

use bus::samples::{Command, Go, Header, Tick};
use bus::{Bus, BusError, Inputs, Subscriber, Trust, Wakeable};
use sim::arbiter::Arbiter;

/// What the plant applies in a step: the tick it publishes and integrates.
pub struct Actuation(pub Tick);

/// Where the plant's inputs wait: the arbiter, and the trust of the plant's bus (a `Go` admits
/// the process of the controller it names active, see [`Go::active_pid`]).
pub struct ActuationBuffers {
    arbiter: Arbiter,
    trust: Arc<Trust>,
}

impl ActuationBuffers {
    /// The buffers of a plant whose next step is `arbiter`'s, on a bus with `trust`.
    pub fn new(arbiter: Arbiter, trust: Arc<Trust>) -> Self {
        Self { arbiter, trust }
    }
}

impl Inputs for Actuation {
    type Subscribers = (Subscriber<Go>, Subscriber<Command>);
    type Buffers = ActuationBuffers;

    fn subscribe(bus: &Bus) -> Result<Self::Subscribers, BusError> {
        Ok((bus.subscriber()?, bus.subscriber()?))
    }

    fn sources(subs: &Self::Subscribers) -> Vec<&dyn Wakeable> {
        vec![&subs.0, &subs.1]
    }

    /// The go-aheads first: the one that names a controller admits its process before its
    /// commands are read.
    fn receive(
        subs: &Self::Subscribers,
        bufs: &mut Self::Buffers,
        _next: Option<u64>,
    ) -> Result<(), BusError> {
        subs.0.drain(|go| {
            bufs.trust.admit(u32::try_from(go.active_pid).unwrap_or(0));
            bufs.arbiter.push_go(go);
        })?;
        subs.1.drain_from(|c, origin| bufs.arbiter.push_command(c, origin))?;
        Ok(())
    }

    fn take_ready(bufs: &mut Self::Buffers) -> Option<Self> {
        bufs.arbiter.take().map(Actuation)
    }

    fn header(&self) -> Header {
        self.0.header
    }
}
