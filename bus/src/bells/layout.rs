//! The layout of a run's shared page: per topic the set of its waiters and the count of its
//! samples, and a slot per waiter.

use std::sync::atomic::{AtomicU32, AtomicU64};

use super::SLOTS;
use crate::topic::Topic;

/// One waiter's doorbell (a cache line, so that slots do not share one).
#[repr(C, align(64))]
pub(super) struct Slot {
    /// Bumped by every publish on a topic of `topics`; the waiter sleeps on it.
    pub(super) word: AtomicU32,
    /// 1 while the owner sleeps in `futex` (or is about to).
    pub(super) sleeping: AtomicU32,
    /// Bit `Topic as u32` set for every topic the waiter waits for; 0 for a free slot.
    pub(super) topics: AtomicU32,
    /// Pid of the owner; 0 for a free slot.
    pub(super) owner: AtomicU32,
}

/// Samples published on one topic (a cache line, written by each publish on it).
#[repr(C, align(64))]
pub(super) struct Count(pub(super) AtomicU64);

/// The shared page.
#[repr(C)]
pub(super) struct Page {
    /// Per topic, the slots that wait for it (bit i: slot i).
    pub(super) waiters: [AtomicU64; Topic::ALL.len()],
    /// Per topic, the samples published on it.
    pub(super) published: [Count; Topic::ALL.len()],
    pub(super) slots: [Slot; SLOTS],
    /// Pid of the supervisor that created the page: the only page of the run that other
    /// processes take is the one their run's supervisor created.
    pub(super) creator: AtomicU32,
}

/// The bit of `topic` in [`Slot::topics`].
pub(super) fn bit(topic: Topic) -> u32 {
    1 << topic as u32
}
