//! The generic node loop that turns any component's `step` into a process: wait (asleep) until
//! every input of step k is there, step, publish the outputs stamped with step k, repeat; leave
//! on a [`Stop`], on SIGINT/SIGTERM, or when the run's supervisor process is gone.

use std::time::{Duration, Instant};

use crate::bus::Bus;
use crate::error::BusError;
use crate::ports::{Publisher, Subscriber, Wakeable};
use crate::samples::{Event, EventKind, Header, InstanceId, Record, Stop, failure_text};
use crate::step_buffer::{StepBuffer, ready_step};
use crate::topic::Sample;
use crate::trust::Foreign;
use crate::waiter::{Waiter, Wake, with_waiter};

/// How long the loop sleeps at most between checks that the supervisor is alive; a node of a
/// SIGKILLed supervisor exits within about twice this.
pub const LIVENESS_PERIOD: Duration = Duration::from_millis(100);

/// A component's computation of one lockstep step, free of any IPC.
pub trait Component {
    /// The samples of step k it needs, a tuple such as `(Estimate, Reference)`.
    type Inputs: Inputs;
    /// The samples of step k it produces, a tuple such as `(Measurement, PlantTruth)`.
    type Outputs: Outputs;
    /// Its failure.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Computes step k from the inputs of step k. The loop overwrites the outputs' headers
    /// with step k, the inputs' simulated time and this node's instance id.
    fn step(&mut self, inputs: Self::Inputs) -> Result<Self::Outputs, Self::Error>;

    /// Called once the node's own ports exist, right before it announces itself ready: a
    /// component that reads samples it does not sleep on (side inputs) subscribes to them
    /// here. Subscribed earlier, their buffers could fill up while the node's ports are still
    /// being created, and a publisher discards what a full buffer cannot take.
    fn join(&mut self, bus: &Bus) -> Result<(), BusError> {
        let _ = bus;
        Ok(())
    }

    /// Publishers refused by the side inputs' subscribers since the last call (the loop
    /// reports those of the inputs it sleeps on itself).
    fn foreign(&self) -> Vec<Foreign> {
        Vec::new()
    }
}

/// Why [`run_node`] returned normally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeExit {
    /// The supervisor published a [`Stop`] for this node (or all nodes).
    Stopped,
    /// SIGINT or SIGTERM.
    Terminated,
    /// No live supervisor process is left in the run.
    SupervisorGone,
}

/// A failure of [`run_node`].
#[derive(Debug, thiserror::Error)]
pub enum NodeError<E: std::error::Error + 'static> {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The component's `step` failed.
    #[error("step {step} failed: {source}")]
    Component {
        /// The step whose computation failed.
        step: u64,
        /// The component's error.
        source: E,
    },
}

/// Runs `component` as a node of `bus`'s run until it is stopped. After its ports exist it
/// publishes an [`Event`] of kind [`EventKind::ComponentStart`] whose `subject` is its
/// instance id: the supervisor's signal that the node is ready for its first step. A failed
/// step is reported as an [`EventKind::ComponentFault`] event with the error's text before
/// the error is returned.
pub fn run_node<C: Component>(bus: &Bus, component: &mut C) -> Result<NodeExit, NodeError<C::Error>>
where
    <C::Inputs as Inputs>::Buffers: Default,
{
    run_node_with(bus, component, Default::default())
}

/// [`run_node`] for inputs whose buffers decide by rules of their own when a step is ready
/// (the plant's arbitration between a command and the supervisor's decision), set up by the
/// caller.
pub fn run_node_with<C: Component>(
    bus: &Bus,
    component: &mut C,
    mut buffers: <C::Inputs as Inputs>::Buffers,
) -> Result<NodeExit, NodeError<C::Error>> {
    let inputs = C::Inputs::subscribe(bus)?;
    let stop = bus.subscriber::<Stop>()?;
    let outputs = C::Outputs::advertise(bus)?;
    let events = bus.publisher::<Event>()?;
    let mut sources = C::Inputs::sources(&inputs);
    sources.push(&stop);

    with_waiter(&sources, |waiter| {
        component.join(bus)?;
        if announce(bus, waiter, &events)? == Wake::Terminate {
            return Ok(NodeExit::Terminated);
        }
        let mut next = None;
        let mut watch = SupervisorWatch::new();
        loop {
            if stop_requested(bus, &stop)? {
                return Ok(NodeExit::Stopped);
            }
            C::Inputs::receive(&inputs, &mut buffers, next)?;
            report_foreign(bus, &events, sources.iter().flat_map(|s| s.take_foreign()))?;
            report_foreign(bus, &events, component.foreign())?;
            while let Some(set) = C::Inputs::take_ready(&mut buffers) {
                let step = set.header().step;
                match step_stamped(component, bus.instance(), set) {
                    Ok(out) => out.publish(&outputs)?,
                    Err(e) => return Err(report_failure(bus, &events, e)),
                }
                next = Some(step + 1);
            }
            if waiter.wait(LIVENESS_PERIOD)? == Wake::Terminate {
                return Ok(NodeExit::Terminated);
            }
            if watch.supervisor_gone(bus)? {
                return Ok(NodeExit::SupervisorGone);
            }
        }
    })?
}

/// How long a node whose step failed keeps its ports after reporting the failure, so that the
/// supervisor (woken by the report) reads it before the process ends.
const REPORT_LINGER: Duration = Duration::from_millis(100);

/// Reports a failed step as an [`EventKind::ComponentFault`] event with the error's text
/// (best effort: the failure is what is returned), then lingers [`REPORT_LINGER`].
fn report_failure<E: std::error::Error>(
    bus: &Bus,
    events: &Publisher<Event>,
    error: NodeError<E>,
) -> NodeError<E> {
    if let NodeError::Component { step, source } = &error {
        let text = failure_text(bus.role(), bus.instance(), *step, source);
        let header = Header { step: *step, sender: bus.instance(), ..Header::default() };
        let event = Event::new(header, EventKind::ComponentFault, bus.instance(), &text);
        if events.publish(&event).is_ok() {
            std::thread::sleep(REPORT_LINGER);
        }
    }
    error
}

/// Publishes a [`EventKind::Foreign`] event for each refused publisher.
fn report_foreign(
    bus: &Bus,
    events: &Publisher<Event>,
    foreign: impl IntoIterator<Item = Foreign>,
) -> Result<(), BusError> {
    for f in foreign {
        let header = Header { sender: bus.instance(), ..Header::default() };
        events.publish(&Event::new(header, EventKind::Foreign, bus.instance(), &f.describe()))?;
    }
    Ok(())
}

/// Whether a [`Stop`] addressed to this node has arrived (drains them all).
fn stop_requested(bus: &Bus, stop: &Subscriber<Stop>) -> Result<bool, BusError> {
    let mut stopped = false;
    stop.drain(|s| stopped |= s.applies_to(bus.instance()))?;
    Ok(stopped)
}

/// Publishes the node's [`EventKind::ComponentStart`] event. A first poll installs iceoryx2's
/// SIGINT/SIGTERM handlers before, so a signal from then on always ends the loop cleanly; a
/// signal already pending is returned instead.
fn announce(
    bus: &Bus,
    waiter: &mut Waiter<'_>,
    events: &Publisher<Event>,
) -> Result<Wake, BusError> {
    let wake = waiter.wait(Duration::ZERO)?;
    if wake != Wake::Terminate {
        let ready = format!("{} ready", bus.role());
        let header = Header { sender: bus.instance(), ..Header::default() };
        events.publish(&Event::new(header, EventKind::ComponentStart, bus.instance(), &ready))?;
    }
    Ok(wake)
}

/// A component whose output of a step depends on nothing but the step (the planner's
/// reference): it can publish ahead of the lockstep, so that no one waits for it.
pub trait Lookahead {
    /// The sample whose arrival of step k allows publishing up to step `k + lead`.
    type Input: Sample;
    /// The sample it publishes for each step.
    type Output: Sample;
    /// Its failure.
    type Error: std::error::Error + Send + Sync + 'static;
    /// The output of `step`, header included (the loop sets only the sender).
    fn at_step(&mut self, step: u64) -> Result<Self::Output, Self::Error>;
    /// Whether the outputs from `input`'s step on must go out again (called on every input,
    /// in order; for example, a new consumer joined that missed those published before).
    fn rewinds(&mut self, input: &Self::Input) -> bool;
}

/// Runs `component` like [`run_node`], except that it looks for new inputs every `poll`
/// instead of being woken by each, and on finding input k publishes every output not published
/// yet from step k up to step `k + lead`, in step order (from the step of the earliest input
/// that [`Lookahead::rewinds`], if one does). So nothing in the lockstep waits for
/// it, and no publisher of its input pays for waking it (a wake-up on another core costs the
/// waker several microseconds), as long as the lockstep takes more than `poll` for `lead`
/// steps; it costs its own core one short wake-up per `poll`.
pub fn run_ahead<L: Lookahead>(
    bus: &Bus,
    component: &mut L,
    lead: u64,
    poll: Duration,
) -> Result<NodeExit, NodeError<L::Error>> {
    let inputs = bus.subscriber::<L::Input>()?;
    let stop = bus.subscriber::<Stop>()?;
    let outputs = bus.publisher::<L::Output>()?;
    let events = bus.publisher::<Event>()?;
    with_waiter(&[&stop], |waiter| {
        if announce(bus, waiter, &events)? == Wake::Terminate {
            return Ok(NodeExit::Terminated);
        }
        let mut next: Option<u64> = None;
        let mut watch = SupervisorWatch::new();
        loop {
            if stop_requested(bus, &stop)? {
                return Ok(NodeExit::Stopped);
            }
            report_foreign(
                bus,
                &events,
                inputs.take_foreign().into_iter().chain(stop.take_foreign()),
            )?;
            let (mut newest, mut rewind) = (None, None);
            inputs.drain(|s| {
                let step = s.header().step;
                newest = newest.max(Some(step));
                if component.rewinds(&s) {
                    rewind = Some(rewind.map_or(step, |r: u64| r.min(step)));
                }
            })?;
            if let Some(k) = newest {
                let first = rewind.unwrap_or_else(|| next.map_or(k, |n| n.max(k)));
                let last = k.saturating_add(lead);
                for step in first..=last {
                    let mut out = component
                        .at_step(step)
                        .map_err(|source| NodeError::Component { step, source })?;
                    out.header_mut().sender = bus.instance();
                    outputs.publish(&out)?;
                }
                next = Some(first.max(last + 1));
            }
            if waiter.wait(poll)? == Wake::Terminate {
                return Ok(NodeExit::Terminated);
            }
            if watch.supervisor_gone(bus)? {
                return Ok(NodeExit::SupervisorGone);
            }
        }
    })?
}

/// Checks, at most every [`LIVENESS_PERIOD`], that the run's supervisor process is alive: that
/// its process has not ended ([`crate::process::has_ended`], a read of `/proc/<pid>/stat`), and,
/// at most every [`NODE_CHECK_PERIOD`], that it still has its supervisor node
/// ([`Bus::supervisor_alive`]: a node of another process named after its role does not count).
/// A failed node check (node files changing under a concurrent cleanup) is retried; only
/// [`WATCH_RETRIES`] failures in a row are an error.
struct SupervisorWatch {
    checked: Instant,
    node_checked: Instant,
    failures: u32,
}

/// How often [`SupervisorWatch`] looks for the supervisor's node: iceoryx2 lists every node of
/// the machine for it, reading and parsing each one's files (4.5 million instructions per look
/// in `valgrind --tool=callgrind`, on the chain's core, where every node of the run looked 10
/// times a second). Between these looks, only the supervisor's process is checked.
const NODE_CHECK_PERIOD: Duration = Duration::from_secs(1);

/// Consecutive failed liveness checks after which the node gives up with the error.
const WATCH_RETRIES: u32 = 10;

impl SupervisorWatch {
    fn new() -> Self {
        Self { checked: Instant::now(), node_checked: Instant::now(), failures: 0 }
    }

    fn supervisor_gone(&mut self, bus: &Bus) -> Result<bool, BusError> {
        if self.checked.elapsed() < LIVENESS_PERIOD {
            return Ok(false);
        }
        self.checked = Instant::now();
        if crate::process::has_ended(bus.supervisor()) {
            return Ok(true);
        }
        if self.node_checked.elapsed() < NODE_CHECK_PERIOD {
            return Ok(false);
        }
        self.node_checked = self.checked;
        match bus.supervisor_alive() {
            Ok(alive) => {
                self.failures = 0;
                Ok(!alive)
            }
            Err(_) if self.failures + 1 < WATCH_RETRIES => {
                self.failures += 1;
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }
}

/// Runs one step of `component` exactly as [`run_node`] does: the outputs' headers become
/// `(step, sim_time)` of the inputs' first element and `instance` as sender. An in-process
/// runner that calls this gets bit-identical samples to the multi-process run.
pub fn step_stamped<C: Component>(
    component: &mut C,
    instance: InstanceId,
    inputs: C::Inputs,
) -> Result<C::Outputs, NodeError<C::Error>> {
    let header = Header { sender: instance, ..inputs.header() };
    let mut out = component
        .step(inputs)
        .map_err(|source| NodeError::Component { step: header.step, source })?;
    out.stamp(header);
    Ok(out)
}

/// What a component needs for one step: for a tuple of sample types, one sample of each, all
/// of the same step.
pub trait Inputs: Sized {
    /// One subscriber per element.
    type Subscribers;
    /// Where received samples wait (for a tuple, one [`StepBuffer`] per element).
    type Buffers;
    /// Creates the subscribers.
    fn subscribe(bus: &Bus) -> Result<Self::Subscribers, BusError>;
    /// The subscribers as wait-set sources.
    fn sources(subs: &Self::Subscribers) -> Vec<&dyn Wakeable>;
    /// Moves every waiting sample into its buffer, dropping those older than step `next`.
    fn receive(
        subs: &Self::Subscribers,
        bufs: &mut Self::Buffers,
        next: Option<u64>,
    ) -> Result<(), BusError>;
    /// The next complete set of inputs, taken out (for a tuple: of the earliest step every
    /// buffer holds).
    fn take_ready(bufs: &mut Self::Buffers) -> Option<Self>;
    /// The header the outputs are stamped with (for a tuple, the first element's).
    fn header(&self) -> Header;
}

/// A tuple of sample types that a component produces each step.
pub trait Outputs {
    /// One publisher per element.
    type Publishers;
    /// Creates the publishers.
    fn advertise(bus: &Bus) -> Result<Self::Publishers, BusError>;
    /// Sets every element's header to `header`.
    fn stamp(&mut self, header: Header);
    /// Publishes every element, in tuple order.
    fn publish(&self, pubs: &Self::Publishers) -> Result<(), BusError>;
}

macro_rules! tuples {
    ($(($($t:ident $i:tt),+))*) => {$(
        impl<$($t: Sample),+> Inputs for ($($t,)+) {
            type Subscribers = ($(Subscriber<$t>,)+);
            type Buffers = ($(StepBuffer<$t>,)+);
            fn subscribe(bus: &Bus) -> Result<Self::Subscribers, BusError> {
                Ok(($(bus.subscriber::<$t>()?,)+))
            }
            fn sources(subs: &Self::Subscribers) -> Vec<&dyn Wakeable> {
                vec![$(&subs.$i as &dyn Wakeable),+]
            }
            fn receive(
                subs: &Self::Subscribers,
                bufs: &mut Self::Buffers,
                next: Option<u64>,
            ) -> Result<(), BusError> {
                $(subs.$i.drain(|s| bufs.$i.push(s, next))?;)+
                Ok(())
            }
            fn take_ready(bufs: &mut Self::Buffers) -> Option<Self> {
                let k = ready_step(&[$(bufs.$i.first_step()),+], |k| true $(&& bufs.$i.has(k))+)?;
                Some(($(bufs.$i.take(k)?,)+))
            }
            fn header(&self) -> Header {
                *self.0.header()
            }
        }

        impl<$($t: Sample),+> Outputs for ($($t,)+) {
            type Publishers = ($(Publisher<$t>,)+);
            fn advertise(bus: &Bus) -> Result<Self::Publishers, BusError> {
                Ok(($(bus.publisher::<$t>()?,)+))
            }
            fn stamp(&mut self, header: Header) {
                $(*self.$i.header_mut() = header;)+
            }
            fn publish(&self, pubs: &Self::Publishers) -> Result<(), BusError> {
                $(pubs.$i.publish(&self.$i)?;)+
                Ok(())
            }
        }
    )*};
}

tuples! {
    (A 0)
    (A 0, B 1)
    (A 0, B 1, C 2)
    (A 0, B 1, C 2, D 3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::samples::{Estimate, Measurement, PlantTruth, Reference, Tick};
    use std::convert::Infallible;

    fn est(step: u64) -> Estimate {
        Estimate {
            header: Header { step, sim_time: step as f64, sender: InstanceId(4) },
            ..Default::default()
        }
    }

    fn refer(step: u64) -> Reference {
        Reference {
            header: Header { step, sim_time: step as f64, sender: InstanceId(5) },
            ..Default::default()
        }
    }

    #[test]
    fn a_step_is_taken_only_when_every_input_has_it() {
        type In = (Estimate, Reference);
        let mut bufs = <In as Inputs>::Buffers::default();
        bufs.1.push(refer(0), None);
        bufs.1.push(refer(1), None);
        assert!(In::take_ready(&mut bufs).is_none(), "no estimate yet");
        bufs.0.push(est(0), None);
        let (e, r) = In::take_ready(&mut bufs).expect("step 0 complete");
        assert_eq!((e.header.step, r.header.step), (0, 0));
        assert!(In::take_ready(&mut bufs).is_none(), "reference 1 waits for estimate 1");
        bufs.0.push(est(0), Some(1));
        bufs.0.push(est(1), Some(1));
        let (e, r) = In::take_ready(&mut bufs).expect("step 1 complete");
        assert_eq!((e.header.step, r.header.step), (1, 1));
        assert_eq!(bufs.0.stale(), 1);
    }

    struct Plant;

    impl Component for Plant {
        type Inputs = (Tick,);
        type Outputs = (Measurement, PlantTruth);
        type Error = Infallible;
        fn step(&mut self, (tick,): (Tick,)) -> Result<Self::Outputs, Infallible> {
            let m = Measurement { applied_tau_v: tick.tau_v, ..Default::default() };
            Ok((m, PlantTruth { energy: 2.0, ..Default::default() }))
        }
    }

    #[test]
    fn outputs_are_stamped_with_the_inputs_step_and_time_and_the_instance() {
        let header = Header { step: 42, sim_time: 0.042, sender: InstanceId(1) };
        let tick = Tick { header, tau_v: [1.0, 2.0, 3.0], ..Default::default() };
        let (m, t) = step_stamped(&mut Plant, InstanceId(7), (tick,)).unwrap();
        let stamped = Header { step: 42, sim_time: 0.042, sender: InstanceId(7) };
        assert_eq!((m.header, t.header), (stamped, stamped));
        assert_eq!((m.applied_tau_v, t.energy), ([1.0, 2.0, 3.0], 2.0));
    }
}
