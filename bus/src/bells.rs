//! Doorbells: how a publisher wakes the processes that sleep on its topic. One page of shared
//! memory per run (`/dev/shm/ballbot.<run_id>.bells`) holds a slot per [`Waiter`](crate::Waiter):
//! a futex word, whether its owner sleeps on it, the topics it waits for, and its owner's pid.
//! A publish bumps the word of every slot that waits for the topic and makes a `futex` wake
//! call only for a slot whose owner sleeps.
//!
//! The samples themselves still go through iceoryx2 (zero copy); only the wake-up is ours.
//! iceoryx2's event services wake a listener through a Unix datagram socket (`sendto`,
//! `epoll_wait`, `recvfrom`, an `fcntl` check) and its semaphore-based events wait with a
//! timeout by polling (an adaptive spin, yield and sleep loop), which the lockstep cannot
//! afford on two cores. A futex is the cheapest sleep the kernel offers:
//! `cargo bench -p supervisor --bench handover` compares the three.
//!
//! A process that dies leaves its slots claimed; the next claim in the run frees them (and
//! takes one of them if it needs one). The page of a run is removed when its supervisor's bus
//! is dropped, or by [`cleanup_stale_nodes`](crate::cleanup_stale_nodes) once no process of the
//! run is alive.

use std::ffi::CString;
use std::io;
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use crate::error::BusError;
use crate::run_id::{NAME_ROOT, RunId};
use crate::topic::Topic;

/// Waiters one run can have at once (every port of every process, with room for restarts).
pub const SLOTS: usize = 64;

/// Suffix of a page's file name in `/dev/shm`.
const SUFFIX: &str = ".bells";

/// One waiter's doorbell (a cache line, so that slots do not share one).
#[repr(C, align(64))]
struct Slot {
    /// Bumped by every publish on a topic of `topics`; the waiter sleeps on it.
    word: AtomicU32,
    /// 1 while the owner sleeps in `futex` (or is about to).
    sleeping: AtomicU32,
    /// Bit `Topic as u32` set for every topic the waiter waits for; 0 for a free slot.
    topics: AtomicU32,
    /// Pid of the owner; 0 for a free slot.
    owner: AtomicU32,
}

/// The shared page.
#[repr(C)]
struct Page {
    slots: [Slot; SLOTS],
}

/// A run's page of doorbells, mapped into this process.
#[derive(Debug)]
pub struct Doorbells {
    page: NonNull<Page>,
    /// The page's file name in `/dev/shm`.
    name: String,
}

// SAFETY: the page is only accessed through atomics.
unsafe impl Send for Doorbells {}
// SAFETY: as above.
unsafe impl Sync for Doorbells {}

/// The bit of `topic` in [`Slot::topics`].
fn bit(topic: Topic) -> u32 {
    1 << topic as u32
}

/// The `/dev/shm` file name of `run`'s page (`ballbot.<run>.bells`).
pub(crate) fn file_name(run: &RunId) -> String {
    format!("{NAME_ROOT}.{}{SUFFIX}", run.as_str())
}

/// The run of a page's file name, if it is one.
pub(crate) fn run_of_file(name: &str) -> Option<&str> {
    name.strip_prefix(NAME_ROOT)?.strip_prefix('.')?.strip_suffix(SUFFIX)
}

/// The POSIX shared memory object name (`/<name>`) of the page file `name`.
fn shm_path(name: &str) -> CString {
    CString::new(format!("/{name}")).expect("no NUL in page names")
}

/// Removes the page file `/dev/shm/<name>` (nothing if it is gone already).
pub(crate) fn remove_file(name: &str) -> Result<(), BusError> {
    let path = shm_path(name);
    // SAFETY: a valid C string.
    if unsafe { libc::shm_unlink(path.as_ptr()) } != 0 {
        let e = io::Error::last_os_error();
        if e.kind() != io::ErrorKind::NotFound {
            return Err(doorbell_error("remove", name, e));
        }
    }
    Ok(())
}

fn doorbell_error(action: &'static str, name: &str, e: io::Error) -> BusError {
    BusError::Doorbell { action, page: name.to_owned(), source: e }
}

/// Whether process `pid` no longer exists.
fn is_gone(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
    !alive && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
}

impl Doorbells {
    /// Maps `run`'s page, creating it (zeroed: every slot free) if it does not exist yet.
    pub(crate) fn open(run: &RunId) -> Result<Self, BusError> {
        let name = file_name(run);
        let file = shm_path(&name);
        let size = std::mem::size_of::<Page>();
        // SAFETY: a valid C string; the fd is closed below on every path.
        let fd = unsafe { libc::shm_open(file.as_ptr(), libc::O_CREAT | libc::O_RDWR, 0o600) };
        if fd < 0 {
            return Err(doorbell_error("open", &name, io::Error::last_os_error()));
        }
        // SAFETY: `fd` is open; growing a new file to `size` zero-fills it, a file of that size
        // already (another process created it) is left as it is.
        let mapped = unsafe {
            if libc::ftruncate(fd, size as libc::off_t) != 0 {
                Err(io::Error::last_os_error())
            } else {
                let p = libc::mmap(
                    std::ptr::null_mut(),
                    size,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_SHARED,
                    fd,
                    0,
                );
                if p == libc::MAP_FAILED { Err(io::Error::last_os_error()) } else { Ok(p) }
            }
        };
        // SAFETY: `fd` is open and not used after this.
        unsafe { libc::close(fd) };
        let page = mapped.map_err(|e| doorbell_error("map", &name, e))?;
        Ok(Self { page: NonNull::new(page.cast()).expect("mmap succeeded"), name })
    }

    fn slots(&self) -> &[Slot; SLOTS] {
        // SAFETY: the mapping lives as long as `self` and holds a `Page` (all atomics, valid
        // when zeroed).
        unsafe { &self.page.as_ref().slots }
    }

    /// Wakes every waiter of `topic`: bumps its word, and calls the kernel if it sleeps.
    pub(crate) fn ring(&self, topic: Topic) {
        let bit = bit(topic);
        for slot in self.slots() {
            if slot.topics.load(Ordering::Acquire) & bit != 0 {
                slot.word.fetch_add(1, Ordering::SeqCst);
                if slot.sleeping.load(Ordering::SeqCst) != 0 {
                    futex_wake(&slot.word);
                }
            }
        }
    }

    /// Claims a slot for a waiter of `topics` (a free one, or one whose owner is gone), and
    /// frees every other slot whose owner is gone, so that publishers stop ringing it.
    pub(crate) fn claim(&self, topics: &[Topic]) -> Result<Bell<'_>, BusError> {
        let me = std::process::id();
        let mask = topics.iter().fold(0, |m, t| m | bit(*t));
        let mut bell = None;
        for slot in self.slots() {
            let owner = slot.owner.load(Ordering::Acquire);
            let gone = owner != 0 && owner != me && is_gone(owner);
            let wanted = (bell.is_none() && owner == 0) || gone;
            if !wanted
                || slot
                    .owner
                    .compare_exchange(owner, me, Ordering::AcqRel, Ordering::Acquire)
                    .is_err()
            {
                continue;
            }
            slot.sleeping.store(0, Ordering::SeqCst);
            if bell.is_none() {
                slot.topics.store(mask, Ordering::Release);
                bell = Some(Bell { slot, seen: slot.word.load(Ordering::SeqCst) });
            } else {
                slot.topics.store(0, Ordering::Release);
                slot.owner.store(0, Ordering::Release);
            }
        }
        bell.ok_or_else(|| {
            let full = io::Error::other(format!("all {SLOTS} waiter slots are taken"));
            doorbell_error("claim a slot in", &self.name, full)
        })
    }

    /// Removes the page's file (processes that have it mapped keep it until they unmap).
    pub(crate) fn remove(&self) -> Result<(), BusError> {
        remove_file(&self.name)
    }
}

impl Drop for Doorbells {
    fn drop(&mut self) {
        // SAFETY: the page was mapped with this size in `open` and nothing borrows it any more
        // (every `Bell` borrows `self`).
        unsafe { libc::munmap(self.page.as_ptr().cast(), std::mem::size_of::<Page>()) };
    }
}

/// A claimed slot: what one [`Waiter`](crate::Waiter) sleeps on. Freed when dropped.
pub(crate) struct Bell<'a> {
    slot: &'a Slot,
    /// The word when the waiter last woke: a different value means it was rung since.
    seen: u32,
}

impl Bell<'_> {
    /// Sleeps until the bell is rung or `timeout` passes (returns at once if it was rung since
    /// the last return). True if it was rung. A signal may end the sleep early.
    pub(crate) fn wait(&mut self, timeout: Duration) -> bool {
        let slot = self.slot;
        if slot.word.load(Ordering::SeqCst) == self.seen && !timeout.is_zero() {
            slot.sleeping.store(1, Ordering::SeqCst);
            // The kernel sleeps only if the word is still `seen`, so a ring between the load
            // above and this call is not lost.
            futex_wait(&slot.word, self.seen, timeout);
            slot.sleeping.store(0, Ordering::SeqCst);
        }
        let now = slot.word.load(Ordering::SeqCst);
        let rung = now != self.seen;
        self.seen = now;
        rung
    }
}

impl Drop for Bell<'_> {
    fn drop(&mut self) {
        self.slot.topics.store(0, Ordering::Release);
        self.slot.owner.store(0, Ordering::Release);
    }
}

/// `futex(FUTEX_WAKE)` of every sleeper on `word` (shared between processes: not private).
fn futex_wake(word: &AtomicU32) {
    // SAFETY: `word` is a valid, aligned u32 in shared memory.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, i32::MAX, 0, 0, 0) };
}

/// `futex(FUTEX_WAIT)`: sleeps while `word` is `expected`, at most `timeout`.
fn futex_wait(word: &AtomicU32, expected: u32, timeout: Duration) {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: as above; `ts` outlives the call. Its result (woken, timed out, value changed,
    // interrupted) is read from the word by the caller.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAIT, expected, &ts, 0, 0) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn run(name: &str) -> RunId {
        RunId::new(&format!("bells-{name}-{}", std::process::id())).unwrap()
    }

    #[test]
    fn a_ring_wakes_a_sleeper_of_its_topic_only() {
        let id = run("wake");
        let bells = Doorbells::open(&id).unwrap();
        let mut bell = bells.claim(&[Topic::Command, Topic::Stop]).unwrap();
        assert!(!bell.wait(Duration::from_millis(5)), "nothing rang");
        bells.ring(Topic::Estimate);
        assert!(!bell.wait(Duration::from_millis(5)), "not a topic of this bell");
        let start = Instant::now();
        std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(Duration::from_millis(20));
                bells.ring(Topic::Stop);
            });
            assert!(bell.wait(Duration::from_secs(5)), "woken by the ring");
        });
        let waited = start.elapsed();
        assert!(
            waited >= Duration::from_millis(20) && waited < Duration::from_secs(4),
            "{waited:?}"
        );
        drop(bell);
        bells.remove().unwrap();
    }

    #[test]
    fn a_ring_before_the_wait_is_not_lost() {
        let id = run("early");
        let bells = Doorbells::open(&id).unwrap();
        let mut bell = bells.claim(&[Topic::Tick]).unwrap();
        bells.ring(Topic::Tick);
        let start = Instant::now();
        assert!(bell.wait(Duration::from_secs(5)));
        assert!(start.elapsed() < Duration::from_secs(1));
        assert!(!bell.wait(Duration::ZERO), "one ring wakes once");
        drop(bell);
        bells.remove().unwrap();
    }

    #[test]
    fn slots_are_freed_and_reused_and_a_full_page_is_an_error() {
        let id = run("full");
        let bells = Doorbells::open(&id).unwrap();
        let held: Vec<Bell<'_>> =
            (0..SLOTS).map(|_| bells.claim(&[Topic::Tick]).unwrap()).collect();
        let Err(err) = bells.claim(&[Topic::Tick]) else { panic!("claimed on a full page") };
        let err = err.to_string();
        assert!(err.contains("slots are taken"), "{err}");
        drop(held);
        assert!(std::ptr::eq(bells.claim(&[Topic::Tick]).unwrap().slot, &bells.slots()[0]));
        bells.remove().unwrap();
    }

    #[test]
    fn the_slots_of_a_dead_process_are_taken_over() {
        let id = run("dead");
        let bells = Doorbells::open(&id).unwrap();
        let mut gone = std::process::Command::new("true").spawn().unwrap();
        gone.wait().unwrap();
        for slot in bells.slots() {
            slot.owner.store(gone.id(), Ordering::SeqCst);
            slot.topics.store(bit(Topic::Tick), Ordering::SeqCst);
        }
        let bell = bells.claim(&[Topic::Stop]).expect("a dead owner's slot is free");
        assert_eq!(bell.slot.owner.load(Ordering::SeqCst), std::process::id());
        assert_eq!(bell.slot.topics.load(Ordering::SeqCst), bit(Topic::Stop));
        let others = bells.slots().iter().filter(|s| !std::ptr::eq(*s, bell.slot));
        for slot in others {
            let (owner, topics) =
                (slot.owner.load(Ordering::SeqCst), slot.topics.load(Ordering::SeqCst));
            assert_eq!((owner, topics), (0, 0), "the dead owner's other slots are freed");
        }
        drop(bell);
        bells.remove().unwrap();
    }

    #[test]
    fn page_file_names_round_trip() {
        let id = RunId::new("r-1_x").unwrap();
        assert_eq!(run_of_file(&file_name(&id)), Some("r-1_x"));
        assert_eq!(run_of_file("ballbot_other"), None);
    }
}
