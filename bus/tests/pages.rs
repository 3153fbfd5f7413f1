//! The doorbell pages of runs (`bus::bells`): a page another user created first stops neither
//! a run nor the clean-up, runs that start while a clean-up runs keep their pages, and a
//! process started with the page's name takes that page.

mod common;

use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use bus::bells::{PAGE_BYTES, PAGE_ENV};
use bus::samples::{Event, Header, InstanceId, Tick};
use bus::{Bus, CleanupReport, SUPERVISOR_ROLE, Wake, cleanup_stale_nodes, with_waiter};
use common::{Echo, PATIENCE, await_ready, fresh_run};
use recording::testing::{ROOT, require_tool};

/// This process's effective user id.
fn my_uid() -> u32 {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() }
}

/// Writes the file `path` with `bytes` zero bytes and mode 0600, owned by user and group `uid`.
fn plant_file(path: &Path, bytes: usize, uid: u32) {
    let file =
        std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path).unwrap();
    file.set_len(bytes as u64).unwrap();
    // SAFETY: a plain system call on an open file.
    let chown = unsafe { libc::fchown(file.as_raw_fd(), uid, uid) };
    assert_eq!(chown, 0, "chown {}: {}", path.display(), std::io::Error::last_os_error());
}

/// Whether the file `path` exists (not following a symbolic link).
fn exists(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

#[test]
fn a_page_another_user_created_first_stops_neither_the_run_nor_the_cleanup() {
    if !require_tool(ROOT, my_uid() == 0) {
        return;
    }
    let run = fresh_run("pl");
    // At the name of earlier versions, and at one of this version (with a guessed token).
    let old = PathBuf::from(format!("/dev/shm/ballbot.{run}.bells"));
    let new = PathBuf::from(format!("/dev/shm/ballbot.{run}.0123456789abcdef.bells"));
    for path in [&old, &new] {
        plant_file(path, PAGE_BYTES, 12345);
    }
    let skipped = |report: &CleanupReport, path: &Path| {
        report.skipped_pages.iter().any(|s| s.path == path && s.reason.contains("uid 12345"))
    };
    let report = cleanup_stale_nodes().expect("the clean-up goes on");
    assert!(skipped(&report, &old) && skipped(&report, &new), "{report:?}");
    assert!(exists(&old) && exists(&new), "another user's pages are left alone");

    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(1)).expect("the run starts");
    let page = sup.doorbells().path();
    assert!(page != old && page != new, "the supervisor creates its own page: {page:?}");
    let observer = Bus::open(&run, "observer", InstanceId(2)).unwrap();
    assert_eq!(observer.doorbells().path(), page, "the others take the run's own page");
    let ticks = sup.publisher::<Tick>().unwrap();
    let received = observer.subscriber::<Tick>().unwrap();
    let tick = Tick { header: Header { step: 7, ..Header::default() }, ..Tick::default() };
    with_waiter(&[&received], |w| {
        ticks.publish(&tick).unwrap();
        assert_eq!(w.wait(PATIENCE).unwrap(), Wake::Notified, "rung on the shared page");
        assert_eq!(received.receive().unwrap().map(|t| t.header.step), Some(7));
    })
    .unwrap();
    drop((ticks, received, observer, sup));
    assert!(!exists(&page), "the supervisor removes its page");

    let report = cleanup_stale_nodes().expect("the clean-up goes on");
    assert!(skipped(&report, &old) && skipped(&report, &new), "{report:?}");
    for path in [old, new] {
        std::fs::remove_file(path).unwrap();
    }
}

/// Sets its flag when dropped (also when the test panics).
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

#[test]
fn runs_that_start_while_a_cleanup_runs_keep_their_pages() {
    let done = AtomicBool::new(false);
    let (runs, cleanups) = std::thread::scope(|s| {
        let cleaner = s.spawn(|| {
            let mut cleanups = 0;
            while !done.load(Ordering::SeqCst) {
                cleanup_stale_nodes().expect("a clean-up");
                cleanups += 1;
            }
            cleanups
        });
        let _stop = SetOnDrop(&done);
        let end = Instant::now() + Duration::from_secs(2);
        let mut runs = 0;
        while Instant::now() < end {
            let run = fresh_run("cr");
            let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(1)).expect("a run starts");
            let page = sup.doorbells().path();
            let observer = Bus::open(&run, "observer", InstanceId(2)).expect("its page is found");
            assert_eq!(observer.doorbells().path(), page);
            drop(observer);
            assert!(exists(&page), "{} removed while its run lives", page.display());
            drop(sup);
            runs += 1;
        }
        drop(_stop);
        (runs, cleaner.join().unwrap())
    });
    assert!(runs >= 20 && cleanups >= 20, "{runs} runs, {cleanups} clean-ups");
}

/// Whether the page file `path` holds `pid` (as a slot's owner).
fn holds_pid(path: &Path, pid: u32) -> bool {
    let bytes = std::fs::read(path).unwrap();
    bytes.chunks_exact(4).any(|word| u32::from_ne_bytes(word.try_into().unwrap()) == pid)
}

#[test]
fn a_started_process_takes_the_page_it_is_given_and_others_the_newest() {
    let run = fresh_run("pe");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(1)).unwrap();
    let events = sup.subscriber::<Event>().unwrap();
    let page = sup.doorbells().path();
    // A second page of the run, this user's and of the right size, newer than the real one.
    let decoy = PathBuf::from(format!("/dev/shm/ballbot.{run}.00000000decafbad.bells"));
    plant_file(&decoy, PAGE_BYTES, my_uid());
    let file = std::fs::File::options().write(true).open(&decoy).unwrap();
    file.set_modified(SystemTime::now() + Duration::from_secs(60)).unwrap();

    let given =
        Echo::spawn_with(&run, InstanceId(2), "plant", &[(PAGE_ENV, sup.doorbells().file_name())]);
    with_waiter(&[&events], |w| await_ready(w, &events, &[InstanceId(2)])).unwrap();
    assert!(holds_pid(&page, given.pid()), "the process given the page sleeps on it");
    assert!(!holds_pid(&decoy, given.pid()));

    // One without it takes the newest page; its rings (of its ready event) miss this process,
    // so the decoy is watched for its slot instead.
    let found = Echo::spawn(&run, InstanceId(3), "plant");
    let start = Instant::now();
    while !holds_pid(&decoy, found.pid()) {
        assert!(start.elapsed() < PATIENCE, "the process never took the newest page");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(!holds_pid(&page, found.pid()));
    drop((given, found));
    std::fs::remove_file(decoy).unwrap();
}
