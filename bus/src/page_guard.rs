//! What keeps a truncated doorbell page from killing the processes of its run. A process of
//! the same user can shrink a page's file (`truncate`); touching the mapping past the new end
//! then raises SIGBUS. A handler of SIGBUS replaces the faulting page's mapping by private
//! zeroed memory, so that the access is repeated there and the process goes on, and marks
//! the page lost ([`Guard::lost`]): its rings no longer reach anyone, so every wait ends at
//! its timeout, and the supervisor ends the run with a message. A SIGBUS at any other address
//! goes to the action that was there before.

use std::sync::Once;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::bells::PAGE_BYTES;

/// Pages one process can have guarded at once (tests map many; a component maps one).
const MAX_PAGES: usize = 256;

/// The start address of each guarded page; 0 for a free entry.
static STARTS: [AtomicUsize; MAX_PAGES] = [const { AtomicUsize::new(0) }; MAX_PAGES];

/// Whether each guarded page was found truncated (and replaced by private memory).
static LOST: [AtomicBool; MAX_PAGES] = [const { AtomicBool::new(false) }; MAX_PAGES];

/// The SIGBUS action before the guard's.
static PREVIOUS: OnceLock<libc::sigaction> = OnceLock::new();

/// A guarded mapping of one page (unguarded if every entry is taken); released when dropped.
#[derive(Debug)]
pub(crate) struct Guard {
    index: Option<usize>,
}

/// Guards the mapping of a page that starts at `start` (installs the handler on first use).
pub(crate) fn guard(start: usize) -> Guard {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(install);
    let index = (0..MAX_PAGES).find(|&i| {
        STARTS[i].compare_exchange(0, start, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    });
    if let Some(i) = index {
        LOST[i].store(false, Ordering::SeqCst);
    }
    Guard { index }
}

/// A guard of nothing (what a page holds while it is being unmapped).
pub(crate) fn unguarded() -> Guard {
    Guard { index: None }
}

impl Guard {
    /// Whether the page was found truncated: the mapping is private memory now.
    pub(crate) fn lost(&self) -> bool {
        self.index.is_some_and(|i| LOST[i].load(Ordering::SeqCst))
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(i) = self.index {
            STARTS[i].store(0, Ordering::SeqCst);
        }
    }
}

/// Installs [`on_sigbus`] as the action of SIGBUS, keeping the previous one.
fn install() {
    // SAFETY: plain data, valid when zeroed, filled in before use.
    let mut action: libc::sigaction = unsafe { std::mem::zeroed() };
    action.sa_sigaction = on_sigbus as *const () as usize;
    action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
    // SAFETY: as above.
    let mut previous: libc::sigaction = unsafe { std::mem::zeroed() };
    // SAFETY: `action` is a valid handler description; `previous` is writable.
    unsafe {
        libc::sigemptyset(&mut action.sa_mask);
        if libc::sigaction(libc::SIGBUS, &action, &mut previous) == 0 {
            let _ = PREVIOUS.set(previous);
        }
    }
}

/// The SIGBUS handler: a fault inside a guarded page replaces that page's mapping by private
/// zeroed memory and marks it lost; any other restores the previous action, under which the
/// fault repeats. Only async-signal-safe calls (`mmap`, `sigaction`) and atomics.
extern "C" fn on_sigbus(_: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo for an SA_SIGINFO handler.
    let address = unsafe { (*info).si_addr() } as usize;
    for i in 0..MAX_PAGES {
        let start = STARTS[i].load(Ordering::SeqCst);
        if start != 0 && (start..start + PAGE_BYTES).contains(&address) {
            // SAFETY: replaces exactly the guarded mapping, which this process owns.
            let replaced = unsafe {
                libc::mmap(
                    start as *mut libc::c_void,
                    PAGE_BYTES,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_FIXED | libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                    -1,
                    0,
                )
            };
            if replaced != libc::MAP_FAILED {
                LOST[i].store(true, Ordering::SeqCst);
                return;
            }
        }
    }
    // SAFETY: restores a valid action (the one before, or the default).
    unsafe {
        match PREVIOUS.get() {
            Some(previous) => libc::sigaction(libc::SIGBUS, previous, std::ptr::null_mut()),
            None => {
                libc::signal(libc::SIGBUS, libc::SIG_DFL);
                0
            }
        };
    }
}
