//! [`serve`]: a [`Controller`] as a process of the lockstep.
//!
//! The process sleeps on the estimate of each step and reads the tick (the active instance and
//! the applied torque) and the reference as side inputs: one wake-up per step. Only the
//! instance the tick names active computes; any other answers an idle command (flag
//! [`command_flags::IDLE`]) that the supervisor ignores, so a standby instance can be made
//! active at any step boundary.

use std::time::{Duration, Instant};

use bus::samples::{Command, Estimate, InstanceId, Reference, Tick, command_flags};
use bus::step_buffer::StepBuffer;
use bus::{
    Bus, BusError, Component, Foreign, NodeError, NodeExit, Sample, Subscriber, Trust, Wake,
    run_node,
};
use bus::{affinity, with_waiter};

use crate::io::{Input, Output};
use crate::join::{CONTROLLER_ROLE, Join, JoinError};
use crate::session::Session;

/// A control law: one [`Output`] per [`Input`]. Written once, it runs in the lockstep with
/// [`serve`] (or, from Python, with the `ballbot` package).
pub trait Controller {
    /// Its failure: the step is refused, the supervisor's fallback commands it and the process
    /// is restarted (see the fault model in `docs/architecture.md`).
    type Error: std::error::Error + Send + Sync + 'static;
    /// The command of one step.
    fn step(&mut self, input: &Input) -> Result<Output, Self::Error>;
}

/// Why [`serve`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ServeError<E: std::error::Error + 'static> {
    /// The controller was not admitted.
    #[error(transparent)]
    Join(#[from] JoinError),
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The run's `[safety]` filter could not be built from the admission.
    #[error("the run's safety filter: {0}")]
    Safety(#[from] controller::ControlError),
    /// The link to a run on another host failed, or that run refused this controller.
    #[error("{0}")]
    Link(String),
    /// The controller's `step` failed.
    #[error("controller failed at step {step}: {source}")]
    Step {
        /// The step.
        step: u64,
        /// The controller's error.
        source: E,
    },
}

/// Joins `join`'s run, is admitted, and serves `controller` until the supervisor stops it (or
/// is gone). A failed step is reported to the supervisor as a `ComponentFault` event with the
/// error's text before this returns the error. A remote join (`--connect`) serves it across
/// the network instead ([`link::Remote::serve`]), until the run is over for it.
pub fn serve<C: Controller>(
    controller: &mut C,
    join: &Join,
) -> Result<NodeExit, ServeError<C::Error>> {
    if let Some(remote) = &join.remote {
        return serve_remote(controller, join, remote);
    }
    let trust = Trust::new(&join.run, join.supervisor_pid()?);
    let bus = Bus::open(&join.run, CONTROLLER_ROLE, join.instance)?.trusting(trust);
    let admission = join.handshake(&bus)?;
    let session = Session::of(&admission)?;
    if let Some(cpu) = join.cpu {
        affinity::join_chain(cpu);
    }
    let mut node = Node {
        controller,
        instance: join.instance,
        session,
        patience: Duration::try_from_secs_f64(admission.step_deadline).map_err(|e| {
            JoinError::Malformed {
                name: "admission.step_deadline",
                value: admission.step_deadline.to_string(),
                reason: e.to_string(),
            }
        })?,
        ticks: SideInput::unsubscribed(),
        references: SideInput::unsubscribed(),
    };
    match run_node(&bus, &mut node) {
        Ok(exit) => Ok(exit),
        Err(NodeError::Bus(e) | NodeError::Component { source: NodeFailure::Bus(e), .. }) => {
            Err(e.into())
        }
        Err(NodeError::Component { step, source: NodeFailure::Controller(source) }) => {
            Err(ServeError::Step { step, source })
        }
    }
}

/// Serves `controller` to the run at `remote`'s locator.
fn serve_remote<C: Controller>(
    controller: &mut C,
    join: &Join,
    remote: &link::Remote,
) -> Result<NodeExit, ServeError<C::Error>> {
    let joined = |run: &str| {
        eprintln!("{}: joined run {run} at {}", join.describe, remote.locator);
    };
    match remote
        .serve(&join.describe, join.protocol_version, joined, |input| controller.step(input))
    {
        Ok(()) => Ok(NodeExit::Stopped),
        Err(link::RemoteError::Step { step, source }) => Err(ServeError::Step { step, source }),
        Err(e) => Err(ServeError::Link(e.to_string())),
    }
}

/// A failure inside one step of the node: its side inputs, or the controller.
#[derive(Debug, thiserror::Error)]
enum NodeFailure<E: std::error::Error + 'static> {
    #[error(transparent)]
    Bus(BusError),
    #[error(transparent)]
    Controller(E),
}

/// The controller with the state of the lockstep around it.
struct Node<'c, C: Controller> {
    controller: &'c mut C,
    instance: InstanceId,
    /// Its limits, `[safety]` filter and take-over.
    session: Session,
    /// Longest wait for a late reference (the step deadline).
    patience: Duration,
    ticks: SideInput<Tick>,
    references: SideInput<Reference>,
}

/// The command of an instance that is not active for the step.
fn idle() -> Command {
    Command { flags: command_flags::IDLE, ..Command::default() }
}

impl<C: Controller> Component for Node<'_, C> {
    type Inputs = (Estimate,);
    type Outputs = (Command,);
    type Error = NodeFailure<C::Error>;

    /// The ticks and references are subscribed to only now, right before the node announces
    /// itself: a controller started for a swap may take long to create its ports, and a side
    /// input subscribed earlier could fill its buffer meanwhile (a publisher discards what a
    /// full buffer cannot take), losing the tick of its first active step.
    fn join(&mut self, bus: &Bus) -> Result<(), BusError> {
        self.ticks.subscribe(bus)?;
        self.references.subscribe(bus)
    }

    fn foreign(&self) -> Vec<Foreign> {
        let mut foreign = self.ticks.take_foreign();
        foreign.extend(self.references.take_foreign());
        foreign
    }

    fn step(&mut self, (estimate,): (Estimate,)) -> Result<(Command,), Self::Error> {
        let k = estimate.header.step;
        // No tick of this step: it joined during the step and cannot be its active instance.
        let Some(tick) = self.ticks.take(k).map_err(NodeFailure::Bus)? else {
            return Ok((idle(),));
        };
        if tick.active_controller != self.instance {
            // Not waiting for it, but keeping the references' buffer short.
            self.references.take(k).map_err(NodeFailure::Bus)?;
            return Ok((idle(),));
        }
        let Some(reference) =
            self.references.wait_for(k, self.patience).map_err(NodeFailure::Bus)?
        else {
            return Ok((idle(),));
        };
        let input: Input = self.session.input(estimate, reference, tick.tau_v);
        let output: Output = self.controller.step(&input).map_err(NodeFailure::Controller)?;
        Ok((self.session.command(&input, &output),))
    }
}

/// An input the node does not sleep on, read when the waking input of a step arrives. It is
/// subscribed to when the node joins ([`Component::join`]); before, it has nothing.
struct SideInput<T: Sample> {
    subscriber: Option<Subscriber<T>>,
    held: StepBuffer<T>,
}

impl<T: Sample> SideInput<T> {
    fn unsubscribed() -> Self {
        Self { subscriber: None, held: StepBuffer::default() }
    }

    fn subscribe(&mut self, bus: &Bus) -> Result<(), BusError> {
        self.subscriber = Some(bus.subscriber()?);
        Ok(())
    }

    /// Publishers its subscriber refused since the last call.
    fn take_foreign(&self) -> Vec<Foreign> {
        self.subscriber.as_ref().map_or_else(Vec::new, Subscriber::take_foreign)
    }

    /// The sample of `step`, if it has arrived (older ones are dropped, later ones kept).
    fn take(&mut self, step: u64) -> Result<Option<T>, BusError> {
        let held = &mut self.held;
        if let Some(subscriber) = &self.subscriber {
            subscriber.drain(|s| held.push(s, Some(step)))?;
        }
        Ok(held.take(step))
    }

    /// The sample of `step`, waiting (asleep) up to `timeout` for it.
    fn wait_for(&mut self, step: u64, timeout: Duration) -> Result<Option<T>, BusError> {
        if let Some(sample) = self.take(step)? {
            return Ok(Some(sample));
        }
        let Some(subscriber) = &self.subscriber else { return Ok(None) };
        let end = Instant::now() + timeout;
        with_waiter(&[subscriber], |w| {
            loop {
                let held = &mut self.held;
                subscriber.drain(|s| held.push(s, Some(step)))?;
                if let Some(sample) = held.take(step) {
                    return Ok(Some(sample));
                }
                let left = end.saturating_duration_since(Instant::now());
                if left.is_zero() || w.wait(left)? == Wake::Terminate {
                    return Ok(None);
                }
            }
        })?
    }
}
