//! Tests of the doorbells: rings, waits, slots, and the pages' files.

use std::io;
use std::os::fd::AsRawFd;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime};

use iceoryx2::prelude::*;
use recording::testing::{ROOT, require_tool};

use super::file::{file_name, is_page_of, my_uid, run_of_file};
use super::layout::bit;
use super::*;
use crate::affinity;
use crate::error::BusError;
use crate::run_id::RunId;
use crate::topic::Topic;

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
    assert!(waited >= Duration::from_millis(20) && waited < Duration::from_secs(4), "{waited:?}");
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
    let held: Vec<Bell<'_>> = (0..SLOTS).map(|_| bells.claim(&[Topic::Tick]).unwrap()).collect();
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
    let file =
        std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(&path).unwrap();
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
    assert_eq!(Doorbells::find(&id, std::process::id()).unwrap().file_name(), first.file_name());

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
