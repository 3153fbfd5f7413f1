//! iceoryx2's configuration of every node of a run: its own (a config file's, else its
//! defaults) with its records of nodes and services kept in memory, in [`ICEORYX2_ROOT`].
//!
//! iceoryx2 writes a small file for each node, each service and each port of a node on a
//! service, and syncs each one to its disk (`fsync`) before it goes on. Under its default
//! root, `/tmp/iceoryx2/`, that disk is usually a real one: the supervisor's 14 ports took
//! 42 syncs, 17 to 122 ms on a loaded machine, and each component process waited for its own.
//! On `/dev/shm` (tmpfs, where the shared memory itself lives) a sync costs nothing.

use std::sync::OnceLock;

use iceoryx2::prelude::*;

/// The directory of iceoryx2's records of the runs' nodes and services (its `root-path`), on
/// the memory file system; a config file that sets a root path of its own keeps it.
pub const ICEORYX2_ROOT: &str = "/dev/shm/ballbot-iceoryx2/";

/// The configuration every node, node listing and service of the bus uses.
pub fn iceoryx2_config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(|| {
        crate::bus::quiet_iceoryx2();
        let mut config = Config::global_config().clone();
        if config.global.root_path() == Config::default().global.root_path() {
            let root = Path::new(ICEORYX2_ROOT.as_bytes()).expect("a valid path");
            config.global.set_root_path(&root);
        }
        config
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::samples::{InstanceId, Tick};
    use crate::{Bus, RunId, SUPERVISOR_ROLE, Sample};

    /// Whether `path` is on a tmpfs (`statfs`'s magic number).
    fn on_tmpfs(path: &str) -> bool {
        const TMPFS_MAGIC: i64 = 0x0102_1994;
        let path = std::ffi::CString::new(path).expect("no NUL");
        // SAFETY: a zeroed statfs is a valid out-parameter; `path` is NUL-terminated.
        let mut stat: libc::statfs = unsafe { std::mem::zeroed() };
        let rc = unsafe { libc::statfs(path.as_ptr(), &mut stat) };
        rc == 0 && stat.f_type as i64 == TMPFS_MAGIC
    }

    /// A run's node and services are recorded under [`ICEORYX2_ROOT`], on tmpfs, and found
    /// there by the node listings.
    #[test]
    fn a_runs_records_are_kept_in_memory() {
        let run = RunId::new(&format!("config-test-{}", std::process::id())).expect("run id");
        let bus = Bus::open(&run, SUPERVISOR_ROLE, InstanceId::SUPERVISOR).expect("bus");
        let _ticks = bus.subscriber::<Tick>().expect("subscriber");
        assert_eq!(iceoryx2_config().global.root_path().as_str(), ICEORYX2_ROOT);
        assert!(on_tmpfs(ICEORYX2_ROOT), "{ICEORYX2_ROOT} is on tmpfs");
        let services = std::fs::read_dir(format!("{ICEORYX2_ROOT}services")).expect("services");
        let name = run.scoped(Tick::TOPIC.name());
        let recorded = |e: std::fs::DirEntry| std::fs::read_to_string(e.path()).ok();
        assert!(services.flatten().filter_map(recorded).any(|text| text.contains(&name)));
        let members = crate::members(&run).expect("members");
        assert!(members.iter().any(|m| m.role == SUPERVISOR_ROLE && m.alive), "{members:?}");
    }
}
