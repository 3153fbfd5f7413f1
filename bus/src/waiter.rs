//! Sleeping until any of several subscribers has data: an iceoryx2 [`WaitSet`] over their
//! listeners, with a timeout, and with SIGINT/SIGTERM reported instead of ignored.

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use crate::error::{BusError, ipc};
use crate::ports::Wakeable;

/// Why [`Waiter::wait`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// At least one source was notified (its notifications are consumed: receive its samples).
    Notified,
    /// The timeout passed without a notification.
    Timeout,
    /// The process got SIGINT or SIGTERM.
    Terminate,
}

/// A wait set with a fixed list of sources, valid inside [`with_waiter`].
pub struct Waiter<'w> {
    waitset: &'w WaitSet<ipc::Service>,
    attached: Vec<(WaitSetGuard<'w, 'w, ipc::Service>, &'w Listener<ipc::Service>)>,
}

/// Runs `body` with a [`Waiter`] that sleeps on `sources`. (A wait set borrows what it waits
/// on, hence the scope; create the subscribers first, then wait on them inside `body`.)
pub fn with_waiter<R>(
    sources: &[&dyn Wakeable],
    body: impl FnOnce(&mut Waiter<'_>) -> R,
) -> Result<R, BusError> {
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(ipc("create wait set", "waiter"))?;
    let mut attached = Vec::with_capacity(sources.len());
    for source in sources {
        let listener = source.listener();
        let guard = waitset
            .attach_notification(listener)
            .map_err(ipc("attach listener to wait set", "waiter"))?;
        attached.push((guard, listener));
    }
    let mut waiter = Waiter { waitset: &waitset, attached };
    Ok(body(&mut waiter))
}

impl Waiter<'_> {
    /// Sleeps until a source is notified, `timeout` passes, or a termination signal arrives.
    /// Consumes the notifications of the sources that fired; the caller then receives from
    /// its subscribers (always receive after waking: notifications follow their samples).
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, BusError> {
        match self.round(timeout)? {
            // EINTR: SIGINT/SIGTERM (which the next round reports) or some other signal.
            Round::Interrupted => match self.round(Duration::ZERO)? {
                Round::Terminate => Ok(Wake::Terminate),
                _ => Ok(Wake::Notified),
            },
            Round::Terminate => Ok(Wake::Terminate),
            Round::Fired => Ok(Wake::Notified),
            Round::Quiet => Ok(Wake::Timeout),
        }
    }

    /// One wait-set round.
    fn round(&mut self, timeout: Duration) -> Result<Round, BusError> {
        let mut fired = false;
        let mut failure = None;
        let attached = &self.attached;
        let result = self.waitset.wait_and_process_once_with_timeout(
            |id| {
                for (guard, listener) in attached {
                    if id.has_event_from(guard) {
                        fired = true;
                        if let Err(e) = listener.try_wait(|_| {}) {
                            failure = Some(e);
                        }
                    }
                }
                CallbackProgression::Continue
            },
            timeout,
        );
        if let Some(e) = failure {
            return Err(ipc("consume notification", "waiter")(e));
        }
        Ok(match result.map_err(ipc("wait on wait set", "waiter"))? {
            WaitSetRunResult::TerminationRequest => Round::Terminate,
            WaitSetRunResult::Interrupt => Round::Interrupted,
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled if fired => {
                Round::Fired
            }
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => Round::Quiet,
        })
    }
}

/// Outcome of one wait-set round.
enum Round {
    Fired,
    Quiet,
    Interrupted,
    Terminate,
}
