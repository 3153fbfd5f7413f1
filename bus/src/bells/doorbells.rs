//! [`Doorbells`]: a run's page mapped into this process; creating and finding it, ringing a
//! topic's waiters, and claiming a waiter's slot.

use std::io;
use std::os::fd::{AsRawFd, OwnedFd};
use std::path::PathBuf;
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU64, Ordering};

use super::bell::Bell;
use super::created::created;
use super::file::{
    SUFFIX, doorbell_error, file_name, is_page_of, list_pages, open_checked, open_file, path_of,
    random_token, remove_file,
};
use super::futex::futex_wake;
use super::layout::{Page, Slot, bit};
use super::{PAGE_BYTES, PAGE_ENV, SLOTS};
use crate::affinity;
use crate::error::BusError;
use crate::page_guard::{self, Guard};
use crate::run_id::{NAME_ROOT, RunId};
use crate::topic::Topic;

/// Names [`Doorbells::create`] draws before it gives up (one taken already is a 2^-64 chance).
const CREATE_TRIES: usize = 8;

/// A run's page of doorbells, mapped into this process.
#[derive(Debug)]
pub struct Doorbells {
    page: NonNull<Page>,
    /// The page's file name in `/dev/shm`.
    name: String,
    /// What turns a truncation of the file into [`Doorbells::truncated`] instead of SIGBUS.
    guard: Guard,
}

// SAFETY: the page is only accessed through atomics.
unsafe impl Send for Doorbells {}
// SAFETY: as above.
unsafe impl Sync for Doorbells {}

/// Whether process `pid` no longer exists.
fn is_gone(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
    !alive && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
}

impl Doorbells {
    /// Creates a new page for `run` under a fresh random name (the run's supervisor does), and
    /// maps it.
    pub(crate) fn create(run: &RunId) -> Result<Self, BusError> {
        let any = format!("{NAME_ROOT}.{}.*{SUFFIX}", run.as_str());
        for _ in 0..CREATE_TRIES {
            let token = random_token().map_err(|e| doorbell_error("name", &any, e))?;
            let name = file_name(run, token);
            let fd = match open_file(&name, libc::O_CREAT | libc::O_EXCL) {
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                fd => fd.map_err(|e| doorbell_error("create", &name, e))?,
            };
            // SAFETY: `fd` is open; growing the new, empty file zero-fills it (every slot free).
            let grown = unsafe { libc::ftruncate(fd.as_raw_fd(), PAGE_BYTES as libc::off_t) } == 0;
            let bells = if grown {
                Self::map(fd, name.clone()).inspect(|bells| {
                    bells.page().creator.store(std::process::id(), Ordering::SeqCst);
                })
            } else {
                Err(doorbell_error("size", &name, io::Error::last_os_error()))
            };
            return match bells {
                Ok(bells) => {
                    created().push((run.clone(), bells.name.clone()));
                    Ok(bells)
                }
                Err(e) => {
                    let _ = remove_file(&name);
                    Err(e)
                }
            };
        }
        let taken = io::Error::from(io::ErrorKind::AlreadyExists);
        Err(doorbell_error("create", &any, taken))
    }

    /// Maps the page of `run` that its supervisor, process `supervisor`, created: the one
    /// [`PAGE_ENV`] names if it names such a page, else the newest such page that passes the
    /// checks (see the module doc). A page another process created is refused.
    pub(crate) fn find(run: &RunId, supervisor: u32) -> Result<Self, BusError> {
        let given = std::env::var(PAGE_ENV).ok().filter(|name| is_page_of(name, run));
        if let Some(bells) = given.and_then(|name| Self::open(name).ok())
            && bells.creator() == supervisor
        {
            return Ok(bells);
        }
        let mut names: Vec<String> =
            list_pages().into_iter().map(|(name, _)| name).filter(|n| is_page_of(n, run)).collect();
        names.sort();
        let (mut newest, mut refused) = (None::<((i64, i64), Self)>, None);
        for name in names {
            let opened = open_checked(&name).and_then(|(fd, stat)| {
                let bells = Self::map(fd, name.clone())?;
                match bells.creator() {
                    creator if creator == supervisor => Ok((stat, bells)),
                    creator => Err(BusError::BadPage {
                        path: path_of(&name),
                        problem: format!(
                            "it was created by pid {creator}, not by the run's supervisor (pid \
                             {supervisor})"
                        ),
                    }),
                }
            });
            match opened {
                Ok((stat, bells)) => {
                    let age = (stat.st_mtime, stat.st_mtime_nsec);
                    if newest.as_ref().is_none_or(|(a, _)| age >= *a) {
                        newest = Some((age, bells));
                    }
                }
                Err(e) => {
                    refused.get_or_insert(e);
                }
            }
        }
        match (newest, refused) {
            (Some((_, bells)), _) => Ok(bells),
            (None, Some(e)) => Err(e),
            (None, None) => Err(BusError::NoPage { run: run.clone() }),
        }
    }

    /// Maps the existing page file `name` after checking it.
    pub(super) fn open(name: String) -> Result<Self, BusError> {
        let (fd, _) = open_checked(&name)?;
        Self::map(fd, name)
    }

    /// Maps the page file `name`, open as `fd` and checked.
    fn map(fd: OwnedFd, name: String) -> Result<Self, BusError> {
        // SAFETY: `fd` is open and of `PAGE_BYTES` bytes, which only this user can change (it
        // owns the file and no other user may write it). The mapping outlives the descriptor.
        let page = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                PAGE_BYTES,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd.as_raw_fd(),
                0,
            )
        };
        if page == libc::MAP_FAILED {
            return Err(doorbell_error("map", &name, io::Error::last_os_error()));
        }
        let guard = page_guard::guard(page as usize);
        Ok(Self { page: NonNull::new(page.cast()).expect("mmap succeeded"), name, guard })
    }

    /// Whether the page's file was found truncated by another process (see
    /// [`crate::page_guard`]): this process's mapping is private memory now, its rings reach
    /// no one and its waits end at their timeouts. The run cannot go on.
    pub fn truncated(&self) -> bool {
        self.guard.lost()
    }

    /// The pid of the supervisor that created the page.
    pub fn creator(&self) -> u32 {
        self.page().creator.load(Ordering::SeqCst)
    }

    /// The page's file name in `/dev/shm` (what [`PAGE_ENV`] holds).
    pub fn file_name(&self) -> &str {
        &self.name
    }

    /// The page's path (`/dev/shm/<file name>`).
    pub fn path(&self) -> PathBuf {
        path_of(&self.name)
    }

    /// The mapped page.
    pub(super) fn page(&self) -> &Page {
        // SAFETY: the mapping lives as long as `self` and holds a `Page` (all atomics, valid
        // when zeroed).
        unsafe { self.page.as_ref() }
    }

    /// The page's waiter slots.
    pub(super) fn slots(&self) -> &[Slot; SLOTS] {
        &self.page().slots
    }

    /// The set of slots that wait for `topic`.
    pub(super) fn waiters(&self, topic: Topic) -> &AtomicU64 {
        &self.page().waiters[topic as usize]
    }

    /// Adds slot `index` to (`join`) or removes it from the sets of waiters of the topics in
    /// `mask`.
    pub(super) fn enlist(&self, index: usize, mask: u32, join: bool) {
        for topic in Topic::ALL.into_iter().filter(|t| mask & bit(*t) != 0) {
            if join {
                self.waiters(topic).fetch_or(1 << index, Ordering::SeqCst);
            } else {
                self.waiters(topic).fetch_and(!(1 << index), Ordering::SeqCst);
            }
        }
    }

    /// How many samples were published on `topic` so far (rung, to be exact: every
    /// [`Publisher`](crate::Publisher) rings after it sends). A receiver that reads this before
    /// finding its queue empty has every sample counted in it.
    pub(crate) fn published(&self, topic: Topic) -> u64 {
        self.page().published[topic as usize].0.load(Ordering::SeqCst)
    }

    /// Wakes every waiter of `topic` (call it after sending the sample): counts the sample,
    /// bumps each waiter's word, and calls the kernel for a waiter that sleeps.
    pub(crate) fn ring(&self, topic: Topic) {
        self.page().published[topic as usize].0.fetch_add(1, Ordering::SeqCst);
        let mut waiters = self.waiters(topic).load(Ordering::SeqCst);
        while waiters != 0 {
            let slot = &self.slots()[waiters.trailing_zeros() as usize];
            waiters &= waiters - 1;
            slot.word.fetch_add(1, Ordering::SeqCst);
            if slot.sleeping.load(Ordering::SeqCst) != 0 {
                futex_wake(&slot.word);
            }
        }
    }

    /// Claims a slot for a waiter of `topics` (a free one, or one whose owner is gone), and
    /// frees every other slot whose owner is gone, so that publishers stop ringing it.
    pub(crate) fn claim(&self, topics: &[Topic]) -> Result<Bell<'_>, BusError> {
        let me = std::process::id();
        let mask = topics.iter().fold(0, |m, t| m | bit(*t));
        let mut bell = None;
        for (index, slot) in self.slots().iter().enumerate() {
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
            self.enlist(index, slot.topics.swap(0, Ordering::SeqCst), false);
            if bell.is_none() {
                slot.topics.store(mask, Ordering::SeqCst);
                self.enlist(index, mask, true);
                let seen = slot.word.load(Ordering::SeqCst);
                let patient = affinity::on_chain_core();
                bell = Some(Bell { bells: self, index, seen, yields: patient });
            } else {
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
        created().retain(|(_, name)| *name != self.name);
        remove_file(&self.name).map_err(|e| doorbell_error("remove", &self.name, e))
    }
}

impl Drop for Doorbells {
    fn drop(&mut self) {
        // No longer guarded before it is unmapped (the address may be mapped again).
        drop(std::mem::replace(&mut self.guard, page_guard::unguarded()));
        // SAFETY: the page was mapped with this size in `open` and nothing borrows it any more
        // (every `Bell` borrows `self`).
        unsafe { libc::munmap(self.page.as_ptr().cast(), PAGE_BYTES) };
    }
}
