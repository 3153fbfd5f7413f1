//! Keeping the lockstep's chain on one core and the supervisor beside it.
//!
//! The chain of a step (plant, estimator, controller) has exactly one process working at a
//! time, so one core is all it can use, and a hand-over between two processes on the same
//! core is a plain context switch; across cores each hand-over wakes an idle core, which costs
//! several times more (on the 2-core VM this was measured on: 117 us against 42 us per step of
//! scenario 1). The supervisor is not a hand-over of the chain (the plant takes its commands
//! directly), so its lockstep thread runs on another core, deciding each step while the chain
//! runs the next (except under `--realtime`, where each step waits for the supervisor anyway
//! and waking an idle core across cores every step costs more than the step). Start-up work
//! (planning, catch-up replay) runs before a process pins itself, anywhere, and threads off the
//! lockstep (the MCAP writer, the Rerun sink, the planner) keep the whole mask.
//!
//! A thread that joins the chain's core ([`join_chain`]) yields the core before it sleeps
//! when it waits (see [`crate::bells`]), so that a hand-over is one task switch.
//!
//! Pinning is best effort: where the system refuses it, the run goes on unpinned.

use std::cell::Cell;
use std::os::unix::process::CommandExt;
use std::process::Command;

/// The CPUs a thread may run on.
#[derive(Clone, Copy)]
pub struct CpuMask(libc::cpu_set_t);

impl std::fmt::Debug for CpuMask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|c| unsafe { libc::CPU_ISSET(*c, &self.0) })
            .collect();
        f.debug_tuple("CpuMask").field(&cpus).finish()
    }
}

impl CpuMask {
    /// The calling thread's mask, if the system tells it.
    pub fn of_current_thread() -> Option<Self> {
        // SAFETY: an all-zero cpu_set_t is a valid empty set; the call writes at most its size.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let size = std::mem::size_of::<libc::cpu_set_t>();
        (unsafe { libc::sched_getaffinity(0, size, &mut set) } == 0).then_some(Self(set))
    }

    /// Only `cpu`; empty (a mask the system refuses to apply) for a CPU beyond the set's
    /// size, such as a mistyped `BALLBOT_CPU`.
    pub fn single(cpu: usize) -> Self {
        // SAFETY: as above; CPU_SET is given a CPU within the set's size only.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        if cpu < libc::CPU_SETSIZE as usize {
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        Self(set)
    }

    /// Applies the mask to the calling thread; false if the system refused.
    pub fn apply_to_current_thread(&self) -> bool {
        let size = std::mem::size_of::<libc::cpu_set_t>();
        // SAFETY: the set is initialised and `size` is its size.
        unsafe { libc::sched_setaffinity(0, size, &self.0) == 0 }
    }

    /// Makes `command`'s process start with this mask, whatever its parent's thread is pinned to.
    pub fn apply_to_child(&self, command: &mut Command) {
        let mask = *self;
        // SAFETY: the hook runs between fork and exec and only makes one system call, which is
        // async-signal-safe; a refusal leaves the inherited mask.
        unsafe {
            command.pre_exec(move || {
                mask.apply_to_current_thread();
                Ok(())
            });
        }
    }
}

impl CpuMask {
    /// A CPU of the mask other than `cpu` (the lowest), if it has one.
    pub fn other_than(&self, cpu: usize) -> Option<usize> {
        // SAFETY: CPU_ISSET reads the initialised set within its size.
        (0..libc::CPU_SETSIZE as usize)
            .find(|c| *c != cpu && unsafe { libc::CPU_ISSET(*c, &self.0) })
    }
}

/// The CPU the calling thread runs on now.
pub fn current_cpu() -> Option<usize> {
    // SAFETY: no arguments; returns -1 on failure.
    usize::try_from(unsafe { libc::sched_getcpu() }).ok()
}

thread_local! {
    /// Whether the thread joined the chain's core ([`join_chain`]).
    static ON_CHAIN_CORE: Cell<bool> = const { Cell::new(false) };
}

/// Pins the calling thread to the chain's core `cpu`, where its waiters yield the core before
/// they sleep (see [`crate::bells`]); false if the system refused (it then sleeps at once).
pub fn join_chain(cpu: usize) -> bool {
    let pinned = CpuMask::single(cpu).apply_to_current_thread();
    ON_CHAIN_CORE.set(pinned);
    pinned
}

/// Whether the calling thread runs on the chain's core ([`join_chain`]).
pub(crate) fn on_chain_core() -> bool {
    ON_CHAIN_CORE.get()
}

/// The calling thread pinned to the CPU it was running on; its mask is restored when dropped.
#[derive(Debug)]
pub struct Pinned {
    cpu: usize,
    original: CpuMask,
}

impl Pinned {
    /// Pins the calling thread to its current CPU, if the system allows it.
    pub fn here() -> Option<Self> {
        let original = CpuMask::of_current_thread()?;
        let cpu = current_cpu()?;
        CpuMask::single(cpu).apply_to_current_thread().then_some(Self { cpu, original })
    }

    /// The CPU.
    pub fn cpu(&self) -> usize {
        self.cpu
    }

    /// The thread's mask before it was pinned.
    pub fn original(&self) -> CpuMask {
        self.original
    }
}

impl Drop for Pinned {
    fn drop(&mut self) {
        self.original.apply_to_current_thread();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinned_thread_stays_on_its_cpu_and_gets_its_mask_back() {
        std::thread::spawn(|| {
            let before = format!("{:?}", CpuMask::of_current_thread().expect("mask"));
            {
                let pinned = Pinned::here().expect("pinning is allowed here");
                let mask = CpuMask::of_current_thread().unwrap();
                assert_eq!(format!("{mask:?}"), format!("CpuMask([{}])", pinned.cpu()));
                assert_eq!(current_cpu(), Some(pinned.cpu()));
                assert_eq!(format!("{:?}", pinned.original()), before);
            }
            assert_eq!(format!("{:?}", CpuMask::of_current_thread().unwrap()), before);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_cpu_beyond_the_set_is_refused_not_a_panic() {
        std::thread::spawn(|| {
            let before = format!("{:?}", CpuMask::of_current_thread().expect("mask"));
            assert_eq!(format!("{:?}", CpuMask::single(5000)), "CpuMask([])");
            assert!(!join_chain(5000), "an empty mask cannot be applied");
            assert!(!on_chain_core());
            assert_eq!(format!("{:?}", CpuMask::of_current_thread().unwrap()), before);
        })
        .join()
        .unwrap();
    }
}
