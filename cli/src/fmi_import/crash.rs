//! A crash (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) inside an FMU's code ends its process,
//! as any crash does; the supervisor sees the component die and applies the scenario's policy.
//! What this module adds is the message: while an fmi3 call runs, a signal handler knows the
//! FMU and the step, and writes `error: the FMU <file> crashed (signal N) inside fmi3DoStep at
//! step K` to stderr before the process dies of the signal.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The signals of a crash.
const CRASHES: [libc::c_int; 5] =
    [libc::SIGSEGV, libc::SIGBUS, libc::SIGFPE, libc::SIGILL, libc::SIGABRT];

/// `error: the FMU <file> crashed (signal `, written by the handler.
static PREFIX: OnceLock<Vec<u8>> = OnceLock::new();
/// Whether an fmi3 call is running.
static INSIDE: AtomicBool = AtomicBool::new(false);
/// The step of the running call.
static STEP: AtomicU64 = AtomicU64::new(0);

/// Installs the handler for the FMU `fmu` (once per process).
pub fn watch(fmu: &std::path::Path) {
    let prefix = format!("error: the FMU {} crashed (signal ", fmu.display()).into_bytes();
    if PREFIX.set(prefix).is_err() {
        return;
    }
    for signal in CRASHES {
        // SAFETY: a zeroed sigaction with a valid handler and flags is a valid argument;
        // the handler only calls async-signal-safe functions (write, signal).
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_crash as *const () as libc::sighandler_t;
            action.sa_flags = libc::SA_SIGINFO | libc::SA_RESETHAND | libc::SA_ONSTACK;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// Runs `call` (an fmi3 call of step `step`) with the handler naming it.
pub fn inside<T>(step: u64, call: impl FnOnce() -> T) -> T {
    STEP.store(step, Ordering::Relaxed);
    INSIDE.store(true, Ordering::SeqCst);
    let result = call();
    INSIDE.store(false, Ordering::SeqCst);
    result
}

/// The decimal digits of `n` into `buf`; the slice written.
fn digits(mut n: u64, buf: &mut [u8; 20]) -> &[u8] {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            return &buf[i..];
        }
    }
}

extern "C" fn on_crash(signal: libc::c_int, _: *mut libc::siginfo_t, _: *mut libc::c_void) {
    if INSIDE.load(Ordering::SeqCst)
        && let Some(prefix) = PREFIX.get()
    {
        let (mut a, mut b) = ([0u8; 20], [0u8; 20]);
        let parts: [&[u8]; 5] = [
            prefix,
            digits(signal as u64, &mut a),
            b") inside fmi3DoStep at step ",
            digits(STEP.load(Ordering::Relaxed), &mut b),
            b"\n",
        ];
        for part in parts {
            // SAFETY: write(2) is async-signal-safe; the buffers are valid for their length.
            unsafe { libc::write(2, part.as_ptr().cast(), part.len()) };
        }
    }
    // SA_RESETHAND restored the default action: returning re-runs the faulting instruction,
    // which now ends the process with the signal (raise it for a signal sent, as SIGABRT).
    // SAFETY: raise is async-signal-safe.
    unsafe { libc::raise(signal) };
}

#[cfg(test)]
mod tests {
    #[test]
    fn digits_of_a_step() {
        let mut buf = [0u8; 20];
        assert_eq!(super::digits(0, &mut buf), b"0");
        assert_eq!(super::digits(1207, &mut buf), b"1207");
        assert_eq!(super::digits(u64::MAX, &mut buf), b"18446744073709551615");
    }
}
