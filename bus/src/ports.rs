//! Typed ports: a [`Publisher`] that sends a sample zero-copy and then rings the doorbells of
//! the topic's waiters ([`crate::bells`]), and a [`Subscriber`] that a
//! [`Waiter`](crate::Waiter) can sleep on. Both open their services with the same quality of
//! service, so that every process of a run (and a foreign one) agrees on it.

use std::sync::Arc;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;

use crate::bells::Doorbells;
use crate::error::{BusError, ipc};
use crate::topic::{Sample, Topic};

/// Quality of service of every service of a run: sized so that nothing is ever dropped in the
/// lockstep (a live subscriber is at most a few steps behind) while a dead subscriber's full
/// buffer never blocks a publisher.
pub mod qos {
    /// Publishers per topic: the owner, a second controller during a swap, restarted
    /// components not yet cleaned up, a foreign process in tests; every node on `event`.
    pub const MAX_PUBLISHERS: usize = 8;
    /// Subscribers per topic: the consumer(s), the supervisor, swap tools, tests.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Processes that may open one service.
    pub const MAX_NODES: usize = 16;
    /// Samples a subscriber buffers before a publisher discards new ones for it. In lockstep a
    /// subscriber holds at most a few; the margin covers a supervisor busy with logging.
    pub const SUBSCRIBER_BUFFER: usize = 64;
}

type PubSubFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

/// Opens (or creates) the publish-subscribe service `name` for `T` with [`qos`].
fn open_data<T: Sample>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PubSubFactory<T>, BusError> {
    let service_name = ServiceName::new(name).map_err(ipc("name a service", name))?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(false)
        .history_size(0)
        .subscriber_max_buffer_size(qos::SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(1)
        .max_publishers(qos::MAX_PUBLISHERS)
        .max_subscribers(qos::MAX_SUBSCRIBERS)
        .max_nodes(qos::MAX_NODES)
        .open_or_create()
        .map_err(ipc("open publish-subscribe service", name))
}

/// Sends samples of type `T` on its topic of one run.
#[derive(Debug)]
pub struct Publisher<T: Sample> {
    data: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    bells: Arc<Doorbells>,
    name: String,
}

impl<T: Sample> Publisher<T> {
    /// Creates the publisher of service `name` (`ballbot/<run_id>/<topic>`).
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        bells: &Arc<Doorbells>,
        name: &str,
    ) -> Result<Self, BusError> {
        let data = open_data::<T>(node, name)?
            .publisher_builder()
            .max_loaned_samples(1)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(ipc("create publisher", name))?;
        Ok(Self { data, bells: Arc::clone(bells), name: name.to_owned() })
    }

    /// Writes `sample` straight into shared memory (loan, write, send: no other copy), then
    /// wakes the readers. Returns how many subscribers received it; one whose buffer is full
    /// (only a dead or stuck process) does not, and does not block the publisher.
    pub fn publish(&self, sample: &T) -> Result<usize, BusError> {
        let loan = self.data.loan_uninit().map_err(ipc("loan a sample", &self.name))?;
        let recipients =
            loan.write_payload(*sample).send().map_err(ipc("send a sample", &self.name))?;
        self.bells.ring(T::TOPIC);
        Ok(recipients)
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// Something a [`Waiter`](crate::Waiter) can sleep on.
pub trait Wakeable {
    /// The doorbells of its run.
    fn doorbells(&self) -> &Doorbells;
    /// The topic whose publishers ring.
    fn topic(&self) -> Topic;
}

/// Receives samples of type `T` from its topic of one run.
#[derive(Debug)]
pub struct Subscriber<T: Sample> {
    data: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    bells: Arc<Doorbells>,
    name: String,
}

impl<T: Sample> Subscriber<T> {
    /// Creates the subscriber of service `name` (`ballbot/<run_id>/<topic>`).
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        bells: &Arc<Doorbells>,
        name: &str,
    ) -> Result<Self, BusError> {
        let data = open_data::<T>(node, name)?
            .subscriber_builder()
            .buffer_size(qos::SUBSCRIBER_BUFFER)
            .create()
            .map_err(ipc("create subscriber", name))?;
        Ok(Self { data, bells: Arc::clone(bells), name: name.to_owned() })
    }

    /// The oldest sample not yet received, copied out of shared memory, or `None`.
    pub fn receive(&self) -> Result<Option<T>, BusError> {
        let sample = self.data.receive().map_err(ipc("receive", &self.name))?;
        Ok(sample.map(|s| *s.payload()))
    }

    /// Calls `f` on every sample waiting, oldest first; returns how many there were.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, BusError> {
        let mut n = 0;
        while let Some(sample) = self.receive()? {
            f(sample);
            n += 1;
        }
        Ok(n)
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl<T: Sample> Wakeable for Subscriber<T> {
    fn doorbells(&self) -> &Doorbells {
        &self.bells
    }

    fn topic(&self) -> Topic {
        T::TOPIC
    }
}
