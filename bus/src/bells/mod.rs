//! Doorbells: how a publisher wakes the processes that sleep on its topic. One page of shared
//! memory per run holds a slot per [`Waiter`](crate::Waiter): a futex word, whether its owner
//! sleeps on it, the topics it waits for, and its owner's pid. Beside the slots, per topic, the
//! set of slots that wait for it (changed only when a waiter comes or goes, so every core keeps
//! it cached) and a count of the samples published on it. A publish bumps its topic's count
//! and the word of every slot in its set, and makes a `futex` wake call only for a slot whose
//! owner sleeps. A [`Subscriber`](crate::Subscriber) that found its queue empty looks again
//! only once its topic's count has moved (or after many calls, for samples of a foreign process
//! that does not ring the run's page).
//!
//! # Yielding before sleeping
//!
//! A thread on the chain's core ([`affinity::join_chain`](crate::affinity::join_chain)) does
//! not go to sleep at once: it first gives the core away with `sched_yield` until it is rung,
//! for at most [`YIELD_LIMIT`], and only then sleeps. The chain's processes take turns on that
//! core, so the one whose input is published next is the one the core goes to, and neither
//! side calls `futex`: the publisher sees its reader awake (no wake call) and the reader needs
//! no timer. A hand-over is then one `sched_yield` and one task switch instead of a `futex`
//! wake, a `futex` wait with its timer and the switches around them (`cargo bench -p cli
//! --bench handover`, rings `bus` and `bus, yielding`). A yielding thread takes no time from one
//! that works on its core (it gives the core back at once), only from an idle core. A waiter
//! whose last wait outlasted [`YIELD_LIMIT`] (the chain paced by `--realtime`, or waiting for
//! a slow process) sleeps at once next time.
//!
//! The samples themselves still go through iceoryx2 (zero copy); only the wake-up is ours.
//! iceoryx2's event services wake a listener through a Unix datagram socket (`sendto`,
//! `epoll_wait`, `recvfrom`, an `fcntl` check) and its semaphore-based events wait with a
//! timeout by polling (an adaptive spin, yield and sleep loop), which the lockstep cannot
//! afford on two cores. A futex is the cheapest sleep the kernel offers:
//! `cargo bench -p cli --bench handover` compares the three.
//!
//! # The page's file
//!
//! - **Name**: `/dev/shm/ballbot.<run_id>.<token>.bells`, where `<token>` is 64 random bits
//!   (16 lowercase hex digits). Run ids can be guessed (`--run-id`, or pid and clock); the
//!   token cannot, so no one can create a run's page before it, be it to have the run adopt
//!   it or to make its creation fail.
//! - **Creation**: only the run's supervisor creates the page, as its [`Bus`](crate::Bus)
//!   opens (after its iceoryx2 node: see [`cleanup_stale_nodes`](crate::cleanup_stale_nodes)),
//!   exclusively (`O_CREAT | O_EXCL`, mode 0600, zeroed: every slot free); a name that exists
//!   already is drawn again. The page records the pid of the process that created it.
//! - **Finding it**: every other process takes only the page that its run's supervisor process
//!   created ([`supervisor_of`](crate::supervisor_of): the supervisor's pid from the
//!   environment, a generated run id, or the oldest live supervisor node): the one
//!   [`PAGE_ENV`] names (the supervisor sets it, from [`created_page`], for the processes it
//!   starts) if it is that page, else the newest page of the run that passes the checks below
//!   and was created by that pid. A page someone else created for the run, by opening a bus as
//!   `supervisor`, is refused with [`BusError::BadPage`](crate::BusError::BadPage); if no page is left, it fails with
//!   the error of the first one refused (by name), or with [`BusError::NoPage`](crate::BusError::NoPage) if there is
//!   none.
//! - **Checks**: a page is opened without following a symbolic link (`O_NOFOLLOW`) and
//!   checked on the open file (`fstat`) before it is mapped: a regular file with one link,
//!   owned by this process's user, writable by no other user, of exactly [`PAGE_BYTES`]. Any
//!   other is refused with [`BusError::BadPage`](crate::BusError::BadPage) naming the file and what is wrong. So no one
//!   else can clear its topic masks or truncate it under the mapping (a SIGBUS in every
//!   process of the run).
//! - **Removal**: the supervisor's bus removes the page when it is dropped;
//!   [`cleanup_stale_nodes`](crate::cleanup_stale_nodes) removes this user's pages of runs
//!   without a live process (also those of earlier versions, `ballbot.<run_id>.bells`) and
//!   skips, with a warning, any other.
//!
//! A process that dies leaves its slots claimed; the next claim in the run frees them (and
//! takes one of them if it needs one).
//!
//! # Modules
//!
//! `layout` is the shared page's layout, `file` names, checks, lists and removes the pages'
//! files, `created` remembers the pages this process created, `doorbells` maps a page and
//! rings and claims its slots, `bell` is a claimed slot that a waiter yields and sleeps on,
//! and `futex` the two kernel calls.

mod bell;
mod created;
mod doorbells;
mod file;
mod futex;
mod layout;
#[cfg(test)]
mod tests;

use std::time::Duration;

pub(crate) use bell::Bell;
pub use created::created_page;
pub use doorbells::Doorbells;
pub(crate) use file::{list_pages, path_of, remove_if_mine};

/// Waiters one run can have at once (every port of every process, with room for restarts):
/// the bits of a topic's set of waiters.
pub const SLOTS: usize = 64;

/// How long a waiter on the chain's core yields the core before it sleeps (see the module
/// documentation): several steps of the lockstep.
pub const YIELD_LIMIT: Duration = Duration::from_micros(100);

/// Size of a page's file in bytes.
pub const PAGE_BYTES: usize = std::mem::size_of::<layout::Page>();

/// Environment variable with the file name (in `/dev/shm`) of the run's page, set by the
/// supervisor for the processes it starts and read by [`Bus::open`](crate::Bus::open).
pub const PAGE_ENV: &str = "BALLBOT_BELLS";
