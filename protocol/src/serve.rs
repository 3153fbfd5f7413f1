//! [`serve`]: a [`Controller`] as a process of the lockstep.
//!
//! The process sleeps on the estimate of each step and reads the tick (the active instance and
//! the applied torque) and the reference as side inputs: one wake-up per step. Only the
//! instance the tick names active computes; any other answers an idle command (flag
//! [`command_flags::IDLE`]) that the supervisor ignores, so a standby instance can be made
//! active at any step boundary.

use std::time::{Duration, Instant};

use bus::samples::{Command, Estimate, Header, InstanceId, Reference, Tick, command_flags};
use bus::step_buffer::StepBuffer;
use bus::{
    Bus, BusError, Component, Foreign, NodeError, NodeExit, Sample, Subscriber, Trust, Wake,
    run_node,
};
use bus::{affinity, with_waiter};

use crate::io::{Input, Limits, Output};
use crate::join::{CONTROLLER_ROLE, Join, JoinError};
use crate::safety::{estimate_of, obstacles_of};
use controller::safety::TiltFilter;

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
/// error's text before this returns the error.
pub fn serve<C: Controller>(
    controller: &mut C,
    join: &Join,
) -> Result<NodeExit, ServeError<C::Error>> {
    let trust = Trust::new(&join.run, join.supervisor_pid()?);
    let bus = Bus::open(&join.run, CONTROLLER_ROLE, join.instance)?.trusting(trust);
    let admission = join.handshake(&bus)?;
    let safety = crate::safety::filter_of(&admission)?;
    if let Some(cpu) = join.cpu {
        affinity::join_chain(cpu);
    }
    let mut node = Node {
        controller,
        instance: join.instance,
        limits: Limits::of(&admission),
        safety,
        patience: Duration::try_from_secs_f64(admission.step_deadline).map_err(|e| {
            JoinError::Malformed {
                name: "admission.step_deadline",
                value: admission.step_deadline.to_string(),
                reason: e.to_string(),
            }
        })?,
        takes_over: admission.takes_over != 0,
        started: false,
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
    limits: Limits,
    /// The run's `[safety]` filter, when it is on: every command passes through it.
    safety: Option<TiltFilter>,
    /// Longest wait for a late reference (the step deadline).
    patience: Duration,
    /// This instance replaces another one: its first active step takes over.
    takes_over: bool,
    started: bool,
    ticks: SideInput<Tick>,
    references: SideInput<Reference>,
}

/// The command of an instance that is not active for the step.
fn idle() -> Command {
    Command { flags: command_flags::IDLE, ..Command::default() }
}

impl<C: Controller> Node<'_, C> {
    /// The command of `output`, with its absent diagnostics derived, through the run's
    /// `[safety]` filter when it is on (the controller's torques are then the nominal ones).
    fn command(&mut self, input: &Input, output: &Output) -> Command {
        let reserved =
            command_flags::IDLE | command_flags::SAFETY_FILTERED | command_flags::OBSTACLE_RELAXED;
        let own_flags = output.flags & !reserved;
        let mut command = Command {
            header: Header::default(),
            tau_v: output.tau_v,
            tau: output.tau.unwrap_or_else(|| self.limits.wheel_torques(&output.tau_v)),
            nominal_tau_v: output.nominal_tau_v.unwrap_or(output.tau_v),
            barrier: output.barrier.unwrap_or_else(|| self.limits.barrier(&input.estimate.q)),
            flags: own_flags,
            ..Command::default()
        };
        if let Some(safety) = &mut self.safety {
            let obstacles = obstacles_of(&input.reference);
            let safe = safety.filter_command(
                &estimate_of(&input.estimate),
                obstacles.obstacles(),
                &output.tau_v,
            );
            (command.tau_v, command.tau) = (safe.tau_v, safe.tau);
            command.flags |= safe.flags;
            command.active_rows = safe.rows.mask;
            command.obstacle_multiplier = safe.rows.obstacle_multiplier;
            command.obstacle_margin = safe.rows.obstacle_margin;
        }
        command
    }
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
        let input = Input {
            step: k,
            time: estimate.header.sim_time,
            estimate,
            reference,
            applied_tau_v: tick.tau_v,
            limits: self.limits,
            taking_over: !self.started && self.takes_over,
        };
        self.started = true;
        let output = self.controller.step(&input).map_err(NodeFailure::Controller)?;
        Ok((self.command(&input, &output),))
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
