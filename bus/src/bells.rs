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
//!   `supervisor`, is refused with [`BusError::BadPage`]; if no page is left, it fails with
//!   the error of the first one refused (by name), or with [`BusError::NoPage`] if there is
//!   none.
//! - **Checks**: a page is opened without following a symbolic link (`O_NOFOLLOW`) and
//!   checked on the open file (`fstat`) before it is mapped: a regular file with one link,
//!   owned by this process's user, writable by no other user, of exactly [`PAGE_BYTES`]. Any
//!   other is refused with [`BusError::BadPage`] naming the file and what is wrong. So no one
//!   else can clear its topic masks or truncate it under the mapping (a SIGBUS in every
//!   process of the run).
//! - **Removal**: the supervisor's bus removes the page when it is dropped;
//!   [`cleanup_stale_nodes`](crate::cleanup_stale_nodes) removes this user's pages of runs
//!   without a live process (also those of earlier versions, `ballbot.<run_id>.bells`) and
//!   skips, with a warning, any other.
//!
//! A process that dies leaves its slots claimed; the next claim in the run frees them (and
//! takes one of them if it needs one).

use std::ffi::CString;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::ptr::NonNull;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::affinity;
use crate::error::BusError;
use crate::page_guard::{self, Guard};
use crate::run_id::{NAME_ROOT, RunId};
use crate::topic::Topic;

/// Waiters one run can have at once (every port of every process, with room for restarts):
/// the bits of a topic's set of waiters.
pub const SLOTS: usize = 64;

/// How long a waiter on the chain's core yields the core before it sleeps (see the module
/// documentation): several steps of the lockstep.
pub const YIELD_LIMIT: Duration = Duration::from_micros(100);

/// Size of a page's file in bytes.
pub const PAGE_BYTES: usize = std::mem::size_of::<Page>();

/// Environment variable with the file name (in `/dev/shm`) of the run's page, set by the
/// supervisor for the processes it starts and read by [`Bus::open`](crate::Bus::open).
pub const PAGE_ENV: &str = "BALLBOT_BELLS";

/// Where POSIX shared memory lives on Linux: the directory of the pages.
const SHM_DIR: &str = "/dev/shm";

/// Suffix of a page's file name.
const SUFFIX: &str = ".bells";

/// Hex digits of a page's token.
const TOKEN_DIGITS: usize = 16;

/// Names [`Doorbells::create`] draws before it gives up (one taken already is a 2^-64 chance).
const CREATE_TRIES: usize = 8;

/// The pages this process created (as the supervisor of their runs) and has not removed: run
/// id and file name, oldest first.
static CREATED: Mutex<Vec<(RunId, String)>> = Mutex::new(Vec::new());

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

/// Samples published on one topic (a cache line, written by each publish on it).
#[repr(C, align(64))]
struct Count(AtomicU64);

/// The shared page.
#[repr(C)]
struct Page {
    /// Per topic, the slots that wait for it (bit i: slot i).
    waiters: [AtomicU64; Topic::ALL.len()],
    /// Per topic, the samples published on it.
    published: [Count; Topic::ALL.len()],
    slots: [Slot; SLOTS],
    /// Pid of the supervisor that created the page: the only page of the run that other
    /// processes take is the one their run's supervisor created.
    creator: AtomicU32,
}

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

/// The bit of `topic` in [`Slot::topics`].
fn bit(topic: Topic) -> u32 {
    1 << topic as u32
}

/// The file name of `run`'s page with token `token` (`ballbot.<run>.<token>.bells`).
fn file_name(run: &RunId, token: u64) -> String {
    format!("{NAME_ROOT}.{}.{token:0width$x}{SUFFIX}", run.as_str(), width = TOKEN_DIGITS)
}

/// The run and token of a page's file name: `ballbot.<run>.<token>.bells`, or (no token) the
/// `ballbot.<run>.bells` of earlier versions.
fn parse(name: &str) -> Option<(&str, Option<&str>)> {
    let middle = name.strip_prefix(NAME_ROOT)?.strip_prefix('.')?.strip_suffix(SUFFIX)?;
    let (run, token) = match middle.split_once('.') {
        Some((run, token)) => (run, Some(token)),
        None => (middle, None),
    };
    let hex = |t: &str| {
        t.len() == TOKEN_DIGITS && t.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
    };
    (RunId::new(run).is_ok() && token.is_none_or(hex)).then_some((run, token))
}

/// The run of a page's file name (of this version or an earlier one), if it is one.
pub(crate) fn run_of_file(name: &str) -> Option<&str> {
    parse(name).map(|(run, _)| run)
}

/// Whether `name` is the file name of a page of `run` of this version (with a token).
fn is_page_of(name: &str, run: &RunId) -> bool {
    parse(name).is_some_and(|(r, token)| r == run.as_str() && token.is_some())
}

/// The path of the page file `name`.
pub(crate) fn path_of(name: &str) -> PathBuf {
    Path::new(SHM_DIR).join(name)
}

fn doorbell_error(action: &'static str, name: &str, e: io::Error) -> BusError {
    BusError::Doorbell { action, path: path_of(name), source: e }
}

/// This process's effective user id: the owner of the files it creates.
fn my_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// Why a file owned by `uid` is not this user's, if it is not.
fn not_mine(uid: u32) -> Option<String> {
    let me = my_uid();
    (uid != me).then(|| format!("it is owned by uid {uid}, not by this user (uid {me})"))
}

/// What is wrong with the open page file `stat` describes (see the module doc), if anything.
fn check(stat: &libc::stat) -> Result<(), String> {
    if stat.st_mode & libc::S_IFMT != libc::S_IFREG {
        return Err("it is not a regular file".to_owned());
    }
    if let Some(why) = not_mine(stat.st_uid) {
        return Err(why);
    }
    if stat.st_mode & 0o022 != 0 {
        return Err(format!("other users may write it (mode {:o})", stat.st_mode & 0o777));
    }
    if stat.st_nlink != 1 {
        return Err(format!("it has {} hard links, not 1", stat.st_nlink));
    }
    if stat.st_size != PAGE_BYTES as libc::off_t {
        return Err(format!("it has {} bytes, not {PAGE_BYTES}", stat.st_size));
    }
    Ok(())
}

/// Opens the page file `name` for reading and writing, never through a symbolic link, with
/// the extra `flags` (`O_CREAT | O_EXCL` to create it).
fn open_file(name: &str, flags: libc::c_int) -> io::Result<OwnedFd> {
    let path = CString::new(path_of(name).as_os_str().as_bytes()).expect("no NUL in page names");
    let flags = libc::O_RDWR | libc::O_NOFOLLOW | libc::O_CLOEXEC | flags;
    // SAFETY: a valid C string; the mode is read only with O_CREAT.
    let fd = unsafe { libc::open(path.as_ptr(), flags, 0o600 as libc::c_uint) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: `fd` was just opened and nothing else owns it.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Opens the existing page file `name` and checks it; its file and its status.
fn open_checked(name: &str) -> Result<(OwnedFd, libc::stat), BusError> {
    let fd = open_file(name, 0).map_err(|e| doorbell_error("open", name, e))?;
    // SAFETY: `stat` is plain data, valid when zeroed, and filled in by the call.
    let mut stat: libc::stat = unsafe { std::mem::zeroed() };
    // SAFETY: `fd` is open and `stat` is writable.
    if unsafe { libc::fstat(fd.as_raw_fd(), &mut stat) } != 0 {
        return Err(doorbell_error("inspect", name, io::Error::last_os_error()));
    }
    check(&stat).map_err(|problem| BusError::BadPage { path: path_of(name), problem })?;
    Ok((fd, stat))
}

/// Removes the page file `/dev/shm/<name>` (nothing if it is gone already).
fn remove_file(name: &str) -> io::Result<()> {
    match std::fs::remove_file(path_of(name)) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// The file names of every page (of this version or an earlier one) in `/dev/shm`, with their
/// runs; none if the directory cannot be read.
pub(crate) fn list_pages() -> Vec<(String, String)> {
    let Ok(dir) = std::fs::read_dir(SHM_DIR) else { return Vec::new() };
    dir.flatten()
        .filter_map(|entry| {
            let name = entry.file_name().into_string().ok()?;
            let run = run_of_file(&name)?.to_owned();
            Some((name, run))
        })
        .collect()
}

/// Removes the page file `name` if it is this user's: whether it was there, or why it is left
/// in place (another user's, or the system refused).
pub(crate) fn remove_if_mine(name: &str) -> Result<bool, String> {
    let meta = match std::fs::symlink_metadata(path_of(name)) {
        Ok(meta) => meta,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(format!("it cannot be inspected: {e}")),
    };
    if let Some(why) = not_mine(meta.uid()) {
        return Err(why);
    }
    match std::fs::remove_file(path_of(name)) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(format!("it cannot be removed: {e}")),
    }
}

/// Whether process `pid` no longer exists.
fn is_gone(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
    !alive && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
}

/// 64 random bits from the kernel (`getrandom`).
fn random_token() -> io::Result<u64> {
    let mut bytes = [0u8; 8];
    loop {
        // SAFETY: the kernel writes at most `bytes.len()` bytes into `bytes`.
        let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
        if n == bytes.len() as isize {
            return Ok(u64::from_ne_bytes(bytes));
        }
        let e = io::Error::last_os_error();
        if n >= 0 {
            return Err(io::Error::other("getrandom returned too few bytes"));
        } else if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// The pages this process created, locked (a panic elsewhere leaves the list usable).
fn created() -> std::sync::MutexGuard<'static, Vec<(RunId, String)>> {
    CREATED.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The file name of the page this process created for `run` (as its supervisor) and has not
/// removed, the newest if several: what the supervisor passes in [`PAGE_ENV`] to the
/// processes it starts.
pub fn created_page(run: &RunId) -> Option<String> {
    created().iter().rev().find(|(r, _)| r == run).map(|(_, name)| name.clone())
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
    fn open(name: String) -> Result<Self, BusError> {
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

    fn page(&self) -> &Page {
        // SAFETY: the mapping lives as long as `self` and holds a `Page` (all atomics, valid
        // when zeroed).
        unsafe { self.page.as_ref() }
    }

    fn slots(&self) -> &[Slot; SLOTS] {
        &self.page().slots
    }

    /// The set of slots that wait for `topic`.
    fn waiters(&self, topic: Topic) -> &AtomicU64 {
        &self.page().waiters[topic as usize]
    }

    /// Adds slot `index` to (`join`) or removes it from the sets of waiters of the topics in
    /// `mask`.
    fn enlist(&self, index: usize, mask: u32, join: bool) {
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

/// A claimed slot: what one [`Waiter`](crate::Waiter) sleeps on. Freed when dropped.
pub(crate) struct Bell<'a> {
    bells: &'a Doorbells,
    index: usize,
    /// The word when the waiter last woke: a different value means it was rung since.
    seen: u32,
    /// Whether the next wait yields the core before it sleeps (see the module documentation).
    yields: bool,
}

impl Bell<'_> {
    fn slot(&self) -> &Slot {
        &self.bells.slots()[self.index]
    }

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
    use iceoryx2::prelude::*;
    use recording::testing::{ROOT, require_tool};
    use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
    use std::time::{Instant, SystemTime};

    fn run(name: &str) -> RunId {
        RunId::new(&format!("bells-{name}-{}", std::process::id())).unwrap()
    }

    #[test]
    fn a_ring_wakes_a_sleeper_of_its_topic_only() {
        let id = run("wake");
        let bells = Doorbells::create(&id).unwrap();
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
    fn a_ring_counts_its_sample_and_bumps_only_the_waiters_of_its_topic() {
        let id = run("sets");
        let bells = Doorbells::create(&id).unwrap();
        let (mut ticks, mut commands) =
            (bells.claim(&[Topic::Tick]).unwrap(), bells.claim(&[Topic::Command]).unwrap());
        assert_eq!(bells.waiters(Topic::Tick).load(Ordering::SeqCst), 1 << ticks.index);
        assert_eq!(bells.waiters(Topic::Command).load(Ordering::SeqCst), 1 << commands.index);
        bells.ring(Topic::Tick);
        bells.ring(Topic::Tick);
        assert_eq!((bells.published(Topic::Tick), bells.published(Topic::Command)), (2, 0));
        assert!(ticks.wait(Duration::ZERO), "rung");
        assert!(!commands.wait(Duration::ZERO), "another topic's waiter is left alone");
        let index = ticks.index;
        drop(ticks);
        assert_eq!(bells.waiters(Topic::Tick).load(Ordering::SeqCst), 0, "left the set");
        let word = bells.slots()[index].word.load(Ordering::SeqCst);
        bells.ring(Topic::Tick);
        assert_eq!(bells.slots()[index].word.load(Ordering::SeqCst), word, "a free slot");
        assert_eq!(bells.published(Topic::Tick), 3, "counted without a waiter too");
        drop(commands);
        bells.remove().unwrap();
    }

    #[test]
    fn a_waiter_on_the_chain_core_yields_unless_its_last_wait_outlasted_the_limit() {
        let id = run("yield");
        let bells = Doorbells::create(&id).unwrap();
        let cpu = affinity::current_cpu().expect("the system tells the CPU");
        std::thread::scope(|s| {
            s.spawn(|| {
                let mut bell = bells.claim(&[Topic::Go]).unwrap();
                assert!(!bell.yields, "off the chain's core a waiter sleeps at once");
                assert!(!bell.wait(Duration::from_millis(1)));
                assert!(!bell.yields);
            });
        });
        std::thread::scope(|s| {
            s.spawn(|| {
                assert!(affinity::join_chain(cpu), "pinning is allowed here");
                let mut bell = bells.claim(&[Topic::Go]).unwrap();
                assert!(bell.yields, "on the chain's core");
                assert!(!bell.wait(YIELD_LIMIT * 20), "nothing rang");
                assert!(!bell.yields, "the wait outlasted the limit: sleep at once next time");
                bells.ring(Topic::Go);
                assert!(bell.wait(Duration::from_secs(5)));
                assert!(bell.yields, "a short wait: yield again");
                // Rung from the same core while the waiter yields, and (after 20 ms) while it
                // sleeps: both wake it.
                for pause in [Duration::ZERO, Duration::from_millis(20)] {
                    let bells = &bells;
                    let ringer = s.spawn(move || {
                        affinity::join_chain(cpu);
                        std::thread::sleep(pause);
                        bells.ring(Topic::Go);
                    });
                    let start = Instant::now();
                    assert!(bell.wait(Duration::from_secs(5)), "woken");
                    assert!(start.elapsed() < Duration::from_secs(4));
                    ringer.join().unwrap();
                }
            });
        });
        bells.remove().unwrap();
    }

    #[test]
    fn a_ring_before_the_wait_is_not_lost() {
        let id = run("early");
        let bells = Doorbells::create(&id).unwrap();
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
        let bells = Doorbells::create(&id).unwrap();
        let held: Vec<Bell<'_>> =
            (0..SLOTS).map(|_| bells.claim(&[Topic::Tick]).unwrap()).collect();
        let Err(err) = bells.claim(&[Topic::Tick]) else { panic!("claimed on a full page") };
        let err = err.to_string();
        assert!(err.contains("slots are taken"), "{err}");
        drop(held);
        assert!(std::ptr::eq(bells.claim(&[Topic::Tick]).unwrap().slot(), &bells.slots()[0]));
        bells.remove().unwrap();
    }

    #[test]
    fn the_slots_of_a_dead_process_are_taken_over() {
        let id = run("dead");
        let bells = Doorbells::create(&id).unwrap();
        let mut gone = std::process::Command::new("true").spawn().unwrap();
        gone.wait().unwrap();
        for slot in bells.slots() {
            slot.owner.store(gone.id(), Ordering::SeqCst);
            slot.topics.store(bit(Topic::Tick), Ordering::SeqCst);
        }
        bells.waiters(Topic::Tick).store(u64::MAX, Ordering::SeqCst);
        let bell = bells.claim(&[Topic::Stop]).expect("a dead owner's slot is free");
        assert_eq!(bell.slot().owner.load(Ordering::SeqCst), std::process::id());
        assert_eq!(bell.slot().topics.load(Ordering::SeqCst), bit(Topic::Stop));
        for topic in Topic::ALL {
            let expected = if topic == Topic::Stop { 1 << bell.index } else { 0 };
            assert_eq!(bells.waiters(topic).load(Ordering::SeqCst), expected, "{topic:?}");
        }
        let others = bells.slots().iter().filter(|s| !std::ptr::eq(*s, bell.slot()));
        for slot in others {
            let (owner, topics) =
                (slot.owner.load(Ordering::SeqCst), slot.topics.load(Ordering::SeqCst));
            assert_eq!((owner, topics), (0, 0), "the dead owner's other slots are freed");
        }
        drop(bell);
        bells.remove().unwrap();
    }

    #[test]
    fn a_truncated_page_raises_no_sigbus_and_says_so() {
        let id = run("truncated");
        let (bells, other) = (Doorbells::create(&id).unwrap(), Doorbells::create(&id).unwrap());
        let mut bell = bells.claim(&[Topic::Tick]).unwrap();
        std::fs::File::options().write(true).open(bells.path()).unwrap().set_len(0).unwrap();
        assert!(!bells.truncated(), "noticed when the page is touched");
        bells.ring(Topic::Tick);
        assert!(bells.truncated(), "the ring touched it and went on");
        let start = Instant::now();
        bell.wait(Duration::from_millis(20));
        assert!(start.elapsed() < Duration::from_secs(4), "a wait on it ends");
        drop(bell);
        other.ring(Topic::Tick);
        assert!(!other.truncated() && other.published(Topic::Tick) == 1, "another page is whole");
        bells.remove().unwrap();
        other.remove().unwrap();
    }

    #[test]
    fn page_file_names_round_trip() {
        let id = RunId::new("r-1_x").unwrap();
        let name = file_name(&id, 0xab);
        assert_eq!(name, "ballbot.r-1_x.00000000000000ab.bells");
        assert_eq!(run_of_file(&name), Some("r-1_x"));
        assert!(is_page_of(&name, &id));
        assert!(!is_page_of(&name, &RunId::new("r-1").unwrap()));
        let old = "ballbot.r-1_x.bells";
        assert_eq!(run_of_file(old), Some("r-1_x"), "an earlier version's page");
        assert!(!is_page_of(old, &id), "never opened");
        for junk in [
            "ballbot_other",
            "other.r.bells",
            "ballbot..bells",
            "ballbot.r.abc.bells",
            "ballbot.r.00AB000000000000.bells",
            "ballbot.a.b.0000000000000000.bells",
            "ballbot.r.0000000000000000.bells.x",
        ] {
            assert_eq!(run_of_file(junk), None, "{junk}");
        }
    }

    /// A live node of `run`, so that a clean-up (of another test run) leaves its pages alone.
    fn hold(run: &RunId) -> iceoryx2::node::Node<ipc::Service> {
        let name = NodeName::new(&run.scoped("holder")).unwrap();
        NodeBuilder::new()
            .config(crate::iceoryx2_config())
            .name(&name)
            .create::<ipc::Service>()
            .unwrap()
    }

    /// Writes the page file `name` with `bytes` bytes and mode 0600, owned by `uid`.
    fn plant(name: &str, bytes: u64, uid: u32) -> PathBuf {
        let path = path_of(name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .unwrap();
        file.set_len(bytes).unwrap();
        // SAFETY: a plain system call on an open file.
        let chown = unsafe { libc::fchown(file.as_raw_fd(), uid, uid) };
        assert_eq!(chown, 0, "{}", io::Error::last_os_error());
        path
    }

    /// The file and the problem of a refused page, whose error message names the file.
    fn refusal(opened: Result<Doorbells, BusError>) -> (PathBuf, String) {
        match opened {
            Err(e @ BusError::BadPage { .. }) => {
                let BusError::BadPage { path, problem } = &e else { unreachable!() };
                assert!(e.to_string().contains(path.to_str().unwrap()), "{e}");
                (path.clone(), problem.clone())
            }
            other => panic!("not refused: {other:?}"),
        }
    }

    #[test]
    fn the_supervisor_creates_a_fresh_page_and_the_others_take_the_newest() {
        let id = run("find");
        let _node = hold(&id);
        assert!(matches!(Doorbells::find(&id, std::process::id()), Err(BusError::NoPage { .. })));
        let first = Doorbells::create(&id).unwrap();
        assert!(is_page_of(first.file_name(), &id), "{}", first.file_name());
        let meta = std::fs::symlink_metadata(first.path()).unwrap();
        let (mode, len, uid) = (meta.mode() & 0o777, meta.len(), meta.uid());
        assert_eq!((mode, len, uid), (0o600, PAGE_BYTES as u64, my_uid()));
        assert_eq!(created_page(&id).as_deref(), Some(first.file_name()));
        assert_eq!(
            Doorbells::find(&id, std::process::id()).unwrap().file_name(),
            first.file_name()
        );

        let second = Doorbells::create(&id).unwrap();
        assert_ne!(second.file_name(), first.file_name(), "a fresh name each time");
        assert_eq!(created_page(&id).as_deref(), Some(second.file_name()));
        let file = std::fs::File::options().write(true).open(first.path()).unwrap();
        file.set_modified(SystemTime::now() - Duration::from_secs(60)).unwrap();
        assert_eq!(
            Doorbells::find(&id, std::process::id()).unwrap().file_name(),
            second.file_name(),
            "the newest"
        );

        second.remove().unwrap();
        assert_eq!(created_page(&id).as_deref(), Some(first.file_name()));
        first.remove().unwrap();
        assert_eq!(created_page(&id), None);
        assert!(!first.path().exists());
    }

    #[test]
    fn a_page_another_process_created_is_refused_and_the_run_takes_its_supervisors() {
        let id = run("creator");
        let _node = hold(&id);
        let (mine, theirs) = (Doorbells::create(&id).unwrap(), Doorbells::create(&id).unwrap());
        assert_eq!(mine.creator(), std::process::id());
        theirs.page().creator.store(4242, Ordering::SeqCst);
        let file = std::fs::File::options().write(true).open(mine.path()).unwrap();
        file.set_modified(SystemTime::now() - Duration::from_secs(60)).unwrap();
        let found = Doorbells::find(&id, std::process::id()).unwrap();
        assert_eq!(found.file_name(), mine.file_name(), "the older page, but the supervisor's");
        let (refused, problem) = refusal(Doorbells::find(&id, 7));
        assert!([mine.path(), theirs.path()].contains(&refused), "{refused:?}");
        assert!(problem.contains("not by the run's supervisor (pid 7)"), "{problem}");
        drop(found);
        mine.remove().unwrap();
        theirs.remove().unwrap();
    }

    #[test]
    fn a_page_of_the_wrong_size_is_refused_by_name() {
        let id = run("size");
        let _node = hold(&id);
        let name = file_name(&id, 1);
        for bytes in [0, 100, PAGE_BYTES as u64 + 4096] {
            let path = plant(&name, bytes, my_uid());
            let me = std::process::id();
            for opened in [Doorbells::find(&id, me), Doorbells::open(name.clone())] {
                let (refused, problem) = refusal(opened);
                assert_eq!(refused, path);
                assert!(problem.contains(&format!("{bytes} bytes")), "{problem}");
            }
            std::fs::remove_file(path).unwrap();
        }
    }

    #[test]
    fn a_page_of_another_user_is_refused_and_the_run_takes_its_own() {
        if !require_tool(ROOT, my_uid() == 0) {
            return;
        }
        let id = run("theirs");
        let _node = hold(&id);
        let theirs = plant(&file_name(&id, 0), PAGE_BYTES as u64, 12345);
        let (refused, problem) = refusal(Doorbells::find(&id, std::process::id()));
        assert_eq!(refused, theirs);
        assert!(problem.contains("owned by uid 12345"), "{problem}");
        let mine = Doorbells::create(&id).unwrap();
        assert_eq!(Doorbells::find(&id, std::process::id()).unwrap().file_name(), mine.file_name());
        mine.remove().unwrap();
        std::fs::remove_file(theirs).unwrap();
    }

    #[test]
    fn links_and_pages_others_may_write_are_refused() {
        let (id, target_id) = (run("links"), run("links-target"));
        let (_node, _target_node) = (hold(&id), hold(&target_id));
        let target = Doorbells::create(&target_id).unwrap();

        let link = path_of(&file_name(&id, 2));
        std::os::unix::fs::symlink(target.path(), &link).unwrap();
        match Doorbells::find(&id, std::process::id()) {
            Err(BusError::Doorbell { path, source, .. }) => {
                assert_eq!(path, link);
                assert_eq!(source.raw_os_error(), Some(libc::ELOOP), "not followed");
            }
            other => panic!("a symbolic link was taken: {other:?}"),
        }
        std::fs::remove_file(&link).unwrap();

        let hard = path_of(&file_name(&id, 3));
        std::fs::hard_link(target.path(), &hard).unwrap();
        let (refused, problem) = refusal(Doorbells::find(&id, std::process::id()));
        assert_eq!((refused, problem.as_str()), (hard.clone(), "it has 2 hard links, not 1"));
        std::fs::remove_file(&hard).unwrap();

        let open = plant(&file_name(&id, 4), PAGE_BYTES as u64, my_uid());
        std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o622)).unwrap();
        let (refused, problem) = refusal(Doorbells::find(&id, std::process::id()));
        assert_eq!(refused, open);
        assert!(problem.contains("other users may write it (mode 622)"), "{problem}");
        std::fs::remove_file(&open).unwrap();
        target.remove().unwrap();
    }
}
