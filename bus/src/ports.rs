//! Typed ports: a [`Publisher`] that sends a sample zero-copy and then rings the doorbells of
//! the topic's waiters ([`crate::bells`]), and a [`Subscriber`] that a
//! [`Waiter`](crate::Waiter) can sleep on and that drops the samples of publishers its
//! [`Trust`] does not allow. Both open their services with the same quality of service, so
//! that every process of a run (and a foreign one) agrees on it.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::sync::Arc;

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::service::port_factory::PortFactory as _;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;

use crate::bells::Doorbells;
use crate::error::{BusError, ipc};
use crate::topic::{Sample, Topic};
use crate::trust::{Foreign, Trust, node_of};

/// Quality of service of every service of a run: sized so that nothing is ever dropped in the
/// lockstep (a live subscriber is at most a few steps behind) while a dead subscriber's full
/// buffer never blocks a publisher.
pub mod qos {
    /// Publishers per topic: the owner, controllers during a swap (each with two on `event`,
    /// and a retired one may take a while to leave), restarted components not yet cleaned up,
    /// a foreign process in tests; every node on `event`.
    pub const MAX_PUBLISHERS: usize = 16;
    /// Subscribers per topic: the consumer(s), the supervisor, swap tools, tests.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Processes that may open one service.
    pub const MAX_NODES: usize = 32;
    /// Samples a subscriber buffers before a publisher discards new ones for it. In lockstep a
    /// subscriber holds at most a few; the margin covers a supervisor busy with logging and a
    /// standby controller that lags while it starts (its side inputs must still hold the tick
    /// of the step it takes over: 256 ticks are 64 ms at 4x real time).
    pub const SUBSCRIBER_BUFFER: usize = 256;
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
    /// Publishers whose samples were refused since the last call.
    fn take_foreign(&self) -> Vec<Foreign>;
    /// Samples refused so far.
    fn refused(&self) -> u64;
}

/// Receives samples of type `T` from its topic of one run.
pub struct Subscriber<T: Sample> {
    data: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    service: PubSubFactory<T>,
    bells: Arc<Doorbells>,
    name: String,
    trust: Option<Arc<Trust>>,
    /// Each publisher seen so far, by the id of the connection its samples come through.
    verdicts: RefCell<HashMap<UniquePublisherId, Verdict>>,
    /// The publisher of the last sample and its verdict: most samples come from the publisher
    /// of the one before, whose verdict is then one comparison away (not a hash of its id).
    last_verdict: Cell<Option<(UniquePublisherId, Verdict)>>,
    /// Publishers refused since the last [`Subscriber::take_foreign`].
    foreign: RefCell<Vec<Foreign>>,
    refused: Cell<u64>,
    /// The topic's count of published samples when the queue was last found empty: while the
    /// count stays there, nothing new can be in it (from a publisher that rings this run).
    drained_at: Cell<Option<u64>>,
    /// Samples taken from the queue since `drained_at` was set: once they are as many as the
    /// topic's count has moved since, the queue is known empty again without asking iceoryx2.
    taken_since: Cell<u64>,
    /// Calls answered from `drained_at` without looking, or marked drained by the count,
    /// since the queue was last found empty.
    skipped: Cell<u32>,
    /// Times iceoryx2 was asked for a sample.
    looks: Cell<u64>,
}

/// What a subscriber decided about one publisher, from iceoryx2's record of it.
#[derive(Clone, Copy, Debug)]
struct Verdict {
    /// Whether its samples are taken.
    taken: bool,
    /// The process id of its node (0 if iceoryx2 no longer knows it).
    pid: u32,
}

/// How many calls of [`Subscriber::receive`] in a row may skip looking at the queue, or stop
/// looking before the queue is empty (see there): a sample from a process that does not ring
/// this run's doorbells is seen after at most this many, so that it is refused and reported
/// soon.
const SKIPS: u32 = 1024;

impl<T: Sample> std::fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscriber").field("name", &self.name).finish_non_exhaustive()
    }
}

impl<T: Sample> Subscriber<T> {
    /// Creates the subscriber of service `name` (`ballbot/<run_id>/<topic>`), which takes only
    /// the samples of publishers that `trust` allows (all, without one).
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        bells: &Arc<Doorbells>,
        name: &str,
        trust: Option<Arc<Trust>>,
    ) -> Result<Self, BusError> {
        let service = open_data::<T>(node, name)?;
        let data = service
            .subscriber_builder()
            .buffer_size(qos::SUBSCRIBER_BUFFER)
            .create()
            .map_err(ipc("create subscriber", name))?;
        Ok(Self {
            data,
            service,
            bells: Arc::clone(bells),
            name: name.to_owned(),
            trust,
            verdicts: RefCell::default(),
            last_verdict: Cell::new(None),
            foreign: RefCell::default(),
            refused: Cell::new(0),
            drained_at: Cell::new(None),
            taken_since: Cell::new(0),
            skipped: Cell::new(0),
            looks: Cell::new(0),
        })
    }

    /// The oldest sample not yet received from an allowed publisher, copied out of shared
    /// memory, or `None`. Samples of other publishers are dropped and counted. While no
    /// [`Publisher`] of the run has published on the topic since the queue was last found
    /// empty, or since as many samples as it published were taken, the queue is looked at
    /// only every [`SKIPS`] calls (a sample sent around the run's doorbells, by a foreign
    /// process, waits until then).
    pub fn receive(&self) -> Result<Option<T>, BusError> {
        Ok(self.receive_from()?.map(|(sample, _)| sample))
    }

    /// [`Subscriber::receive`], with the process id of the sample's publisher as iceoryx2
    /// records it on the subscriber's side: the connection the sample came through
    /// (`Sample::origin`, not the publisher id in the sample's header, which the publisher
    /// writes) and the node of that publisher in the service's list, whose id holds the pid
    /// of the process that created it. 0 if iceoryx2 no longer knows the publisher.
    pub fn receive_from(&self) -> Result<Option<(T, u32)>, BusError> {
        let published = self.bells.published(T::TOPIC);
        // A truncated page counts nothing any more: look every time.
        let counted = !self.bells.truncated();
        if counted && self.drained_at.get() == Some(published) && self.skipped.get() < SKIPS {
            self.skipped.set(self.skipped.get() + 1);
            return Ok(None);
        }
        loop {
            self.looks.set(self.looks.get() + 1);
            let Some(sample) = self.data.receive().map_err(ipc("receive", &self.name))? else {
                self.drained_at.set(Some(published));
                self.taken_since.set(0);
                self.skipped.set(0);
                return Ok(None);
            };
            let verdict = self.verdict(sample.origin());
            if verdict.taken {
                if counted {
                    self.count_taken(published);
                }
                return Ok(Some((*sample.payload(), verdict.pid)));
            }
            self.refused.set(self.refused.get() + 1);
        }
    }

    /// Counts a sample taken while the topic's count was `published`. When the samples taken
    /// since the queue was last found empty are as many as the count has moved since, every
    /// counted sample is out of the queue: the queue is marked drained at `published`, and the
    /// next call does not ask iceoryx2 for the sample that is not there (half of a subscriber's
    /// iceoryx2 calls when a sample comes a step). A sample taken before its publisher rang
    /// (it rings right after sending) can leave a counted one in the queue: that ring moves the
    /// count past `published`, and wakes any waiter, so the next call looks again. A sample
    /// that no ring counts (a foreign process's) can be left too: such a mark counts as a
    /// skipped call, so at most [`SKIPS`] calls go by before one looks until the queue is empty.
    fn count_taken(&self, published: u64) {
        let Some(drained) = self.drained_at.get() else { return };
        let taken = self.taken_since.get() + 1;
        if drained.wrapping_add(taken) == published && self.skipped.get() < SKIPS {
            self.drained_at.set(Some(published));
            self.taken_since.set(0);
            self.skipped.set(self.skipped.get() + 1);
        } else {
            self.taken_since.set(taken);
        }
    }

    /// How many times this subscriber has asked iceoryx2 for a sample (calls answered from
    /// the topic's count do not ask).
    pub fn looks(&self) -> u64 {
        self.looks.get()
    }

    /// What this subscriber decided about `publisher` (decided once per publisher).
    fn verdict(&self, publisher: UniquePublisherId) -> Verdict {
        if let Some((last, verdict)) = self.last_verdict.get()
            && last == publisher
        {
            return verdict;
        }
        let verdict = self.decide(publisher);
        self.last_verdict.set(Some((publisher, verdict)));
        verdict
    }

    /// What this subscriber decided about `publisher`, deciding it on its first sample.
    fn decide(&self, publisher: UniquePublisherId) -> Verdict {
        if let Some(verdict) = self.verdicts.borrow().get(&publisher) {
            return *verdict;
        }
        let mut node = None;
        self.service.dynamic_config().list_publishers(|p| {
            if p.publisher_id == publisher {
                node = Some(p.node_id);
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        let (pid, name) = node.as_ref().map_or((0, String::new()), node_of);
        let taken = match &self.trust {
            None => true,
            Some(trust) => node.is_some() && trust.allows(T::TOPIC, pid, &name),
        };
        if !taken {
            self.foreign.borrow_mut().push(Foreign { topic: T::TOPIC, pid, node: name });
        }
        let verdict = Verdict { taken, pid };
        self.verdicts.borrow_mut().insert(publisher, verdict);
        verdict
    }

    /// Publishers refused since the last call (each reported once).
    pub fn take_foreign(&self) -> Vec<Foreign> {
        std::mem::take(&mut *self.foreign.borrow_mut())
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.refused.get()
    }

    /// Calls `f` on every sample waiting, oldest first; returns how many there were.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, BusError> {
        self.drain_from(|sample, _| f(sample))
    }

    /// [`Subscriber::drain`], with the process id of each sample's publisher (see
    /// [`Subscriber::receive_from`]).
    pub fn drain_from(&self, mut f: impl FnMut(T, u32)) -> Result<usize, BusError> {
        let mut n = 0;
        while let Some((sample, pid)) = self.receive_from()? {
            f(sample, pid);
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

    fn take_foreign(&self) -> Vec<Foreign> {
        Subscriber::take_foreign(self)
    }

    fn refused(&self) -> u64 {
        Subscriber::refused(self)
    }
}
