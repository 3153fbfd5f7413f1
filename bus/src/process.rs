//! What `/proc/<pid>` says of a process: its state, its parent, its owner, and whether the
//! supervisor may signal it (the bus checks who started a publisher, the supervisor whether an
//! attached process has ended and whether it may kill it).

use std::os::unix::fs::MetadataExt;

/// The state letter (`R`, `S`, `Z`, ...) and the parent of process `pid`, if it exists.
fn stat(pid: u32) -> Option<(char, u32)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) state ppid ...`; the command name may hold spaces and parentheses.
    let (_, rest) = stat.rsplit_once(')')?;
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.chars().next()?;
    Some((state, fields.next()?.parse().ok()?))
}

/// The parent of process `pid`.
pub fn parent(pid: u32) -> Option<u32> {
    stat(pid).map(|(_, parent)| parent)
}

/// Whether process `pid` has ended: gone, or a zombie waiting for its parent.
pub fn has_ended(pid: u32) -> bool {
    stat(pid).is_none_or(|(state, _)| matches!(state, 'Z' | 'X'))
}

/// How many generations up [`descends_from`] looks (wrappers such as `strace`, `sh -c` or a
/// virtual-environment launcher put a few processes between the supervisor and a controller).
const MAX_GENERATIONS: usize = 8;

/// Whether process `pid` was started by process `ancestor`, directly or through wrappers (up
/// to [`MAX_GENERATIONS`] generations).
pub fn descends_from(pid: u32, ancestor: u32) -> bool {
    let mut current = pid;
    for _ in 0..MAX_GENERATIONS {
        match parent(current) {
            Some(parent) if parent == ancestor => return true,
            Some(parent) if parent > 1 => current = parent,
            _ => return false,
        }
    }
    false
}

/// Whether this process may send a signal to process `pid` that it did not start itself (an
/// attached controller), or why not: `pid` must name one process (above 1: `kill` takes 0
/// for this process group and -1, which is `u32::MAX`, for every process), alive, owned by
/// this process's user, and outside this process's group (the shell or test harness that
/// started the supervisor, and the supervisor itself).
pub fn may_signal(pid: u32) -> Result<(), String> {
    let Some(signed) = libc::pid_t::try_from(pid).ok().filter(|p| *p > 1) else {
        return Err(format!("pid {pid} does not name one process"));
    };
    if has_ended(pid) {
        return Err(format!("process {pid} is not alive"));
    }
    let owner = std::fs::metadata(format!("/proc/{pid}"))
        .map_err(|e| format!("process {pid} cannot be inspected: {e}"))?
        .uid();
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    if owner != me {
        return Err(format!("process {pid} is owned by uid {owner}, not by this user (uid {me})"));
    }
    // SAFETY: plain system calls; getpgid fails (-1) for a process that is gone.
    let (group, mine) = unsafe { (libc::getpgid(signed), libc::getpgrp()) };
    if group < 0 || group == mine {
        return Err(format!("process {pid} is in the supervisor's process group"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::process::CommandExt;

    #[test]
    fn a_child_has_this_process_as_parent_and_ends_as_a_zombie() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().unwrap();
        assert_eq!(parent(child.id()), Some(std::process::id()));
        assert!(!has_ended(child.id()));
        child.kill().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(100));
        assert!(has_ended(child.id()), "killed and not yet reaped: a zombie");
        child.wait().unwrap();
        assert!(has_ended(child.id()) && parent(child.id()).is_none(), "reaped: gone");
    }

    #[test]
    fn only_a_live_process_of_this_user_outside_this_group_may_be_signalled() {
        for pid in [0, 1, u32::MAX, i32::MAX as u32 + 1] {
            let why = may_signal(pid).unwrap_err();
            assert!(why.contains("does not name one process"), "{pid}: {why}");
        }
        let why = may_signal(std::process::id()).unwrap_err();
        assert!(why.contains("process group"), "{why}");
        let mut same_group = std::process::Command::new("sleep").arg("5").spawn().unwrap();
        let mut own_group =
            std::process::Command::new("sleep").arg("5").process_group(0).spawn().unwrap();
        assert!(may_signal(same_group.id()).unwrap_err().contains("process group"));
        assert_eq!(may_signal(own_group.id()), Ok(()));
        for child in [&mut same_group, &mut own_group] {
            child.kill().unwrap();
            child.wait().unwrap();
        }
        assert!(may_signal(own_group.id()).unwrap_err().contains("not alive"), "reaped");
    }
}
