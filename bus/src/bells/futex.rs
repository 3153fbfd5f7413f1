//! The two `futex` calls a doorbell needs: wake the sleepers on a word, and sleep on one.

use std::sync::atomic::AtomicU32;
use std::time::Duration;

/// `futex(FUTEX_WAKE)` of every sleeper on `word` (shared between processes: not private).
pub(super) fn futex_wake(word: &AtomicU32) {
    // SAFETY: `word` is a valid, aligned u32 in shared memory.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, i32::MAX, 0, 0, 0) };
}

/// `futex(FUTEX_WAIT)`: sleeps while `word` is `expected`, at most `timeout`.
pub(super) fn futex_wait(word: &AtomicU32, expected: u32, timeout: Duration) {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: as above; `ts` outlives the call. Its result (woken, timed out, value changed,
    // interrupted) is read from the word by the caller.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAIT, expected, &ts, 0, 0) };
}
