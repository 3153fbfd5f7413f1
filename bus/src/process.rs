//! What `/proc/<pid>/stat` says of a process: its state and its parent (the bus checks who
//! started a publisher, the supervisor whether an attached process has ended).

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
