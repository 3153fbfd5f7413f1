//! [`Bell`]: a claimed slot of a run's page, which one waiter yields and sleeps on.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use super::YIELD_LIMIT;
use super::doorbells::Doorbells;
use super::futex::futex_wait;
use super::layout::Slot;
use crate::affinity;

/// A claimed slot: what one [`Waiter`](crate::Waiter) sleeps on. Freed when dropped.
pub(crate) struct Bell<'a> {
    pub(super) bells: &'a Doorbells,
    pub(super) index: usize,
    /// The word when the waiter last woke: a different value means it was rung since.
    pub(super) seen: u32,
    /// Whether the next wait yields the core before it sleeps (see the module documentation).
    pub(super) yields: bool,
}

impl Bell<'_> {
    /// The claimed slot.
    pub(super) fn slot(&self) -> &Slot {
        &self.bells.slots()[self.index]
    }

    /// Whether the bell was rung since the waiter last woke.
    fn rung(&self) -> bool {
        self.slot().word.load(Ordering::SeqCst) != self.seen
    }

    /// Waits until the bell is rung or `timeout` passes (returns at once if it was rung since
    /// the last return): on the chain's core it first yields the core, then it sleeps. True if
    /// it was rung. A signal may end the sleep early.
    pub(crate) fn wait(&mut self, timeout: Duration) -> bool {
        let start = Instant::now();
        if self.yields && !timeout.is_zero() {
            let limit = YIELD_LIMIT.min(timeout);
            while !self.rung() && start.elapsed() < limit {
                // SAFETY: no preconditions; it cannot fail on Linux.
                unsafe { libc::sched_yield() };
            }
        }
        let left = timeout.saturating_sub(start.elapsed());
        if !self.rung() && !left.is_zero() {
            let slot = self.slot();
            slot.sleeping.store(1, Ordering::SeqCst);
            // The kernel sleeps only if the word is still `seen`, so a ring between the check
            // above and this call is not lost.
            futex_wait(&slot.word, self.seen, left);
            slot.sleeping.store(0, Ordering::SeqCst);
        }
        let now = self.slot().word.load(Ordering::SeqCst);
        let rung = now != self.seen;
        self.seen = now;
        self.yields = affinity::on_chain_core() && start.elapsed() < YIELD_LIMIT;
        rung
    }
}

impl Drop for Bell<'_> {
    fn drop(&mut self) {
        let slot = self.slot();
        self.bells.enlist(self.index, slot.topics.swap(0, Ordering::SeqCst), false);
        slot.owner.store(0, Ordering::Release);
    }
}
