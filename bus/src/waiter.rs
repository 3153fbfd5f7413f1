//! Sleeping until any of several subscribers has data: a [`Doorbell`](crate::bells) slot
//! that the publishers of their topics ring, with a timeout, and with SIGINT/SIGTERM reported
//! instead of ignored.

use std::time::Duration;

use iceoryx2_bb_posix::signal::SignalHandler;

use crate::bells::Bell;
use crate::error::BusError;
use crate::ports::Wakeable;

/// Why [`Waiter::wait`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// A publisher of a source's topic rang since the last return: receive its samples.
    Notified,
    /// The timeout passed without a ring (or a signal other than SIGINT/SIGTERM came).
    Timeout,
    /// The process got SIGINT or SIGTERM.
    Terminate,
}

/// A waiter on a fixed list of sources, valid inside [`with_waiter`].
pub struct Waiter<'w> {
    bell: Bell<'w>,
}

/// Runs `body` with a [`Waiter`] that sleeps on `sources` (all of one run). Create the
/// subscribers first, then wait on them inside `body`: a sample published after the waiter
/// exists always ends a wait, one published before it is simply received.
pub fn with_waiter<R>(
    sources: &[&dyn Wakeable],
    body: impl FnOnce(&mut Waiter<'_>) -> R,
) -> Result<R, BusError> {
    let Some(first) = sources.first() else {
        return Err(BusError::NoSources);
    };
    let bells = first.doorbells();
    if sources.iter().any(|s| !std::ptr::eq(s.doorbells(), bells)) {
        return Err(BusError::MixedRuns);
    }
    let topics: Vec<_> = sources.iter().map(|s| s.topic()).collect();
    let mut waiter = Waiter { bell: bells.claim(&topics)? };
    Ok(body(&mut waiter))
}

impl Waiter<'_> {
    /// Sleeps until a source's topic is rung, `timeout` passes, or a termination signal
    /// arrives. The caller then receives from its subscribers (samples come before their ring).
    /// The first call installs iceoryx2's SIGINT/SIGTERM handlers, which record a signal for
    /// this call to report (a sleep that a signal does not interrupt ends at its timeout).
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, BusError> {
        if termination_requested() {
            return Ok(Wake::Terminate);
        }
        let rung = self.bell.wait(timeout);
        Ok(if termination_requested() {
            Wake::Terminate
        } else if rung {
            Wake::Notified
        } else {
            Wake::Timeout
        })
    }
}

/// Whether SIGINT or SIGTERM came since the first call, which starts iceoryx2's signal handler
/// (from then on the two are recorded instead of ending the process). That handler takes every
/// catchable signal; SIGUSR2, which nothing here uses, goes back to the handler it had (a
/// Python controller's `faulthandler`, which prints where a hung step is, see
/// `supervisor::cosim::procs`).
pub fn termination_requested() -> bool {
    static STARTED: std::sync::Once = std::sync::Once::new();
    STARTED.call_once(|| {
        let mut before = std::mem::MaybeUninit::<libc::sigaction>::zeroed();
        // SAFETY: reads this process's action for one signal into memory of the right type.
        let read = unsafe { libc::sigaction(libc::SIGUSR2, std::ptr::null(), before.as_mut_ptr()) };
        SignalHandler::termination_requested();
        if read == 0 {
            // SAFETY: restores the action read above, initialised by that successful call.
            unsafe { libc::sigaction(libc::SIGUSR2, before.as_ptr(), std::ptr::null_mut()) };
        }
    });
    SignalHandler::termination_requested()
}
