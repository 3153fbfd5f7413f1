//! A controller on another host: two "hosts" on one machine (a network namespace joined to
//! this one by a veth pair; the controller's side also in its own mount namespace with private
//! tmpfs over `/dev/shm` and iceoryx2's folder, so nothing can pass through shared memory),
//! zenoh over TCP between them. The run with the controller across the link is bit-identical
//! to the run with the same controller (Rust, or Python through `ballbot.run(connect=...)`) on
//! the supervisor's host; without `[controller] remote = true` a remote is a standby that
//! `ballbot ps` lists and `ballbot swap --to` makes active; a link cut mid-run falls back and
//! the remote rejoins and takes over again; several remotes join one run, each its own standby,
//! and `swap --to` makes each active in turn; a wrong run key is refused with a message on both
//! sides and an event in the run's log.

mod cosim_common;

use cosim_common::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The supervisor's address on its side of the veth pair, and the controller host's.
const SUPERVISOR_ADDR: &str = "10.77.0.1";
const CONTROLLER_ADDR: &str = "10.77.0.2";

/// Runs `ip args...`; panics with its output unless it succeeds.
fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("run ip");
    assert!(
        out.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The controller's host: a network namespace joined to this one by a veth pair. Removed
/// (namespace, veth and every process in it) when dropped.
struct OtherHost {
    netns: String,
    /// The veth end on the supervisor's side (`ip link set ... down` cuts the link).
    veth: String,
}

impl OtherHost {
    /// Creates it, or panics saying what is missing (these tests need `ip` and root; CI has
    /// both, so they never skip).
    fn create(tag: &str) -> Self {
        assert!(
            have("ip", &["-V"]) && have("unshare", &["--version"]),
            "these tests need `ip` (iproute2) and `unshare` (util-linux)"
        );
        // SAFETY: geteuid has no preconditions.
        assert_eq!(unsafe { libc::geteuid() }, 0, "these tests need root (network namespaces)");
        let netns = format!("bbz-{tag}-{}", std::process::id());
        let veth = format!("bbz{}{tag}", std::process::id() % 100_000);
        let peer = format!("{veth}p");
        let _ = Command::new("ip").args(["netns", "del", &netns]).output();
        ip(&["netns", "add", &netns]);
        let host = Self { netns, veth };
        ip(&["link", "add", &host.veth, "type", "veth", "peer", "name", &peer]);
        ip(&["link", "set", &peer, "netns", &host.netns]);
        ip(&["addr", "add", &format!("{SUPERVISOR_ADDR}/24"), "dev", &host.veth]);
        ip(&["link", "set", &host.veth, "up"]);
        let inside = |args: &[&str]| {
            let mut all = vec!["netns", "exec", &host.netns, "ip"];
            all.extend(args);
            ip(&all);
        };
        inside(&["addr", "add", &format!("{CONTROLLER_ADDR}/24"), "dev", &peer]);
        inside(&["link", "set", &peer, "up"]);
        inside(&["link", "set", "lo", "up"]);
        host
    }

    /// `program args...` on this host, with private `/dev/shm` and iceoryx2 folders, its
    /// stderr piped.
    fn start(&self, program: &Path, args: &[&str]) -> Child {
        let private = "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 \
                       && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$0\" \"$@\"";
        Command::new("ip")
            .args(["netns", "exec", &self.netns, "unshare", "-m", "--propagation", "private"])
            .args(["sh", "-c", private, program.to_str().unwrap()])
            .args(args)
            .env_remove(link::KEY_ENV)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start a process on the other host")
    }

    /// The pids of the processes left in the namespace.
    fn processes(&self) -> String {
        let out = Command::new("ip").args(["netns", "pids", &self.netns]).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for OtherHost {
    fn drop(&mut self) {
        for pid in self.processes().split_whitespace() {
            signal(pid.parse().unwrap_or(0), "KILL");
        }
        let _ = Command::new("ip").args(["netns", "del", &self.netns]).output();
        let _ = Command::new("ip").args(["link", "del", &self.veth]).output();
    }
}

/// The Rust example controller, built as a user would (release, as these tests).
fn rust_example() -> PathBuf {
    let ballbot = Path::new(env!("CARGO_BIN_EXE_ballbot"));
    let status = Command::new(env!("CARGO"))
        .args(["build", "--quiet", "--release", "-p", "lqr-example"])
        .current_dir(root())
        .status()
        .expect("run cargo");
    assert!(status.success(), "cargo build -p lqr-example failed");
    ballbot.with_file_name("lqr-example")
}

/// A fixed run key for a test (the supervisor reads it from `BALLBOT_RUN_KEY`).
fn key(byte: u8) -> String {
    format!("{byte:02x}").repeat(32)
}

/// A locator on the supervisor's side, its port unique to this test process and `tag`.
fn locator(tag: u16) -> String {
    format!("tcp/{SUPERVISOR_ADDR}:{}", 20_000 + (std::process::id() % 20_000) as u16 + tag)
}

/// `ballbot run scenario --listen locator extra...` with run key `key`, in the background.
fn listening_run(scenario: &Path, out: &Path, locator: &str, key: &str, extra: &[&str]) -> Live {
    let (scenario, out) = (scenario.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["run", scenario, "--out", out, "--rerun", "off", "--listen", locator];
    args.extend(extra);
    let mut live = Live::start_with_env(&args, &[(link::KEY_ENV, key)]);
    live.wait_for("waits for a remote controller", Duration::from_secs(60));
    live
}

/// Waits for `child` to end within `timeout`; its output.
fn finished(child: Child, timeout: Duration) -> Output {
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(timeout) {
        Ok(out) => out.expect("wait for the remote controller"),
        Err(_) => {
            signal(pid, "KILL");
            panic!("the remote controller did not end within {timeout:?}")
        }
    }
}

/// Scenario 1, `seconds` long, as `name`; its first controller the first remote one that joins
/// when `remote` (`[controller] remote = true`), else the scenario's own.
fn short_scenario(dir: &TestDir, name: &str, seconds: f64, remote: bool) -> PathBuf {
    scenario_variant(dir, name, "rest_to_rest", |t| {
        t.insert("duration_s".into(), seconds.into());
        if remote {
            set(t, "controller", "remote", true);
        }
    })
}

/// Waits up to `timeout` until `ballbot ps` lists a standby controller of run `run_id` that is
/// a remote one and not one of `seen`; its row.
fn remote_standby(run_id: &str, seen: &[u64], timeout: Duration) -> (String, u64, String, String) {
    let end = Instant::now() + timeout;
    loop {
        let rows = ps(run_id);
        let found = rows.iter().find(|r| r.3.contains("remote: ") && !seen.contains(&r.1));
        if let Some(row) = found.filter(|r| r.2 == "standby") {
            return row.clone();
        }
        assert!(Instant::now() < end, "no new remote standby within {timeout:?}: {rows:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The instance active at each stretch of the run (from `/tick`'s `active_controller`), after
/// checking that every step's command (a step the fallback commanded has none) is the active
/// instance's.
fn active_stretches(log: &Log) -> Vec<u64> {
    let senders: std::collections::BTreeMap<u64, u64> = (log.of("/command").iter())
        .map(|c| (c.step().unwrap(), c.u64("sender").unwrap()))
        .collect();
    let mut actives: Vec<u64> = Vec::new();
    for t in log.of("/tick") {
        let (step, now) = (t.step().unwrap(), t.u64("active_controller").unwrap());
        if let Some(sender) = senders.get(&step) {
            assert_eq!(*sender, now, "step {step}: the command is the active instance's");
        }
        if actives.last() != Some(&now) {
            actives.push(now);
        }
    }
    actives
}

/// The pids of this host's `ballbot remote-proxy` processes of run `run_id` (their gate's
/// socket is named after the run).
fn proxies_of(run_id: &str) -> Vec<u32> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if cmdline.contains("remote-proxy") && cmdline.contains(run_id) {
            found.push(pid);
        }
    }
    found
}

/// Runs scenario 1 (five seconds) with `exec` as its local controller, then again with
/// `remote` (program and arguments, given the locator and the run key) on the other host
/// joined over the link at `locator(port)`; asserts that both ends succeed, that the remote run
/// is the whole run with no step fallen back and its physical channels bit-identical to the
/// local run's, and that nothing is left on the other host. The supervisor's and the remote's
/// stderr, for the caller's own checks.
fn assert_remote_repeats_local(
    tag: &str,
    port: u16,
    exec: &[&str],
    remote: impl Fn(&str, &str) -> Vec<String>,
) -> (String, String) {
    let dir = TestDir::new(&format!("remote-{tag}"));
    let short = short_scenario(&dir, "short.toml", 5.0, true);
    let local = scenario_variant(&dir, "local.toml", "rest_to_rest", |t| {
        t.insert("duration_s".into(), 5.0.into());
        let exec = exec.iter().map(|a| toml::Value::from(*a)).collect();
        set(t, "controller", "exec", toml::Value::Array(exec));
    });
    run_scenario(&local, &dir.join("local"), &[]).assert_ok("the local run");

    let host = OtherHost::create(tag);
    let (at, run_key) = (locator(port), key(0x5a));
    let live = listening_run(&short, &dir.join("remote"), &at, &run_key, &[]);
    let command = remote(&at, &run_key);
    let args: Vec<&str> = command[1..].iter().map(String::as_str).collect();
    let started = host.start(Path::new(&command[0]), &args);
    let (status, stderr) = live.finish(Duration::from_secs(120));
    assert!(status.success(), "the run with the remote controller failed:\n{stderr}");
    let done = finished(started, Duration::from_secs(30));
    let remote_err = String::from_utf8_lossy(&done.stderr).into_owned();
    assert!(done.status.success(), "the remote controller failed:\n{remote_err}");
    assert!(stderr.contains("remote controller") && stderr.contains("joined"), "{stderr}");

    let (a, b) = (Log::read(&dir.join("remote/run.mcap")), Log::read(&dir.join("local/run.mcap")));
    assert_eq!(a.of("/truth").len(), 5_001, "the whole run");
    assert!(a.events_of(bus::samples::EventKind::Fallback).is_empty(), "no step fell back");
    assert_same_physics(&a, &b, &format!("remote vs local {}", exec.join(" ")));
    assert_eq!(host.processes().trim(), "", "nothing left on the controller's host");
    (stderr, remote_err)
}

#[test]
fn a_rust_controller_across_the_link_repeats_the_local_run_bit_for_bit() {
    let _turn = serial();
    let exe = rust_example();
    let exe = exe.to_str().unwrap();
    let (stderr, remote_err) = assert_remote_repeats_local("rs", 0, &[exe], |at, key| {
        [exe, "--connect", at, "--key", key].map(String::from).to_vec()
    });
    assert!(remote_err.contains("joined run"), "{remote_err}");
    assert!(stderr.contains("remote controller \"lqr-example (Rust)\" joined"), "{stderr}");
}

#[test]
fn a_python_controller_across_the_link_repeats_the_local_run_bit_for_bit() {
    let _turn = serial();
    let ok = Command::new("python3").args(["-c", "import ballbot"]).status();
    assert!(
        ok.is_ok_and(|s| s.success()),
        "this test needs the ballbot package: pip install ./python"
    );
    // `connect=` and `key=` given to `ballbot.run` in code, not on the command line.
    let script = "cli/tests/python/remote_pd_eso.py";
    assert_remote_repeats_local("py", 2, &["python3", "examples/python/pd_eso.py"], |at, key| {
        ["/usr/bin/env", "python3", script, at, key].map(String::from).to_vec()
    });
}

#[test]
fn a_wrong_run_key_is_refused_on_both_sides_and_in_the_log_and_ps_lists_the_right_one() {
    let _turn = serial();
    let exe = rust_example();
    let dir = TestDir::new("remote-wrong-key");
    let short = short_scenario(&dir, "short.toml", 5.0, true);
    let host = OtherHost::create("key");
    let (at, run_id) = (locator(1), format!("remote-key-{}", std::process::id()));
    let extra = ["--realtime", "2", "--run-id", &run_id];
    let live = listening_run(&short, &dir.join("run"), &at, &key(0x11), &extra);
    let wrong = finished(
        host.start(&exe, &["--connect", &at, "--key", &key(0x22)]),
        Duration::from_secs(40),
    );
    let wrong_err = String::from_utf8_lossy(&wrong.stderr);
    assert!(!wrong.status.success(), "a wrong key was admitted:\n{wrong_err}");
    assert!(wrong_err.contains("the run key was refused"), "remote side: {wrong_err}");
    // The run still takes the controller with the right key, and completes.
    let right = host.start(&exe, &["--connect", &at, "--key", &key(0x11)]);
    // With `remote = true` it is the run's first controller, and `ps` says what it is.
    let remote = format!("remote: lqr-example (Rust) via {at}");
    let end = Instant::now() + Duration::from_secs(20);
    while !ps(&run_id).iter().any(|r| r.1 == 100 && r.2 == "active" && r.3 == remote) {
        assert!(Instant::now() < end, "ps never listed {remote:?}: {:?}", ps(&run_id));
        std::thread::sleep(Duration::from_millis(50));
    }
    let (status, stderr) = live.finish(Duration::from_secs(120));
    assert!(status.success(), "the run failed:\n{stderr}");
    let refused = stderr.lines().find(|l| l.contains("refused a remote controller"));
    let refused = refused.unwrap_or_else(|| panic!("supervisor side: {stderr}"));
    assert!(refused.contains("the run key was refused"), "supervisor side: {refused}");
    assert!(finished(right, Duration::from_secs(30)).status.success());
    // The run's log names the refused remote by its session, as stderr does.
    let session = refused.split("(session ").nth(1).and_then(|r| r.split(',').next()).unwrap();
    assert_eq!(session.len(), 2 * link::wire::SESSION_BYTES, "{refused}");
    let log = Log::read(&dir.join("run/run.mcap"));
    let events = log.events_of(bus::samples::EventKind::Info);
    let logged = events.iter().find(|e| e.3.contains(&format!("refused remote session {session}")));
    let logged = logged.unwrap_or_else(|| panic!("no refusal of {session} in the log: {events:?}"));
    assert!(logged.3.contains("the run key was refused"), "{logged:?}");
    assert_eq!(log.of("/truth").len(), 5_001, "the refusal did not cost the run a step");
}

#[test]
fn listen_in_process_remote_without_listen_and_remote_with_exec_are_refused() {
    let dir = TestDir::new("remote-refused-flags");
    let out = dir.join("out");
    let listen = ["--in-process", "--listen", "tcp/127.0.0.1:7447"];
    let refused = run_scenario(&scenario("rest_to_rest"), &out, &listen);
    assert!(!refused.status.success(), "--listen with --in-process ran");
    assert!(refused.stderr.contains("--listen"), "{}", refused.stderr);
    let remote = short_scenario(&dir, "remote.toml", 1.0, true);
    let refused = run_scenario(&remote, &out, &[]);
    assert!(!refused.status.success(), "remote = true without --listen ran");
    assert!(
        refused.stderr.contains("[controller] remote = true needs `ballbot run --listen"),
        "{}",
        refused.stderr
    );
    let both = scenario_variant(&dir, "both.toml", "rest_to_rest", |t| {
        set(t, "controller", "remote", true);
        set(t, "controller", "exec", toml::Value::Array(vec!["python3".into()]));
    });
    let refused = run_scenario(&both, &out, &["--listen", "tcp/127.0.0.1:7447"]);
    assert!(!refused.status.success(), "remote = true with exec ran");
    assert!(refused.stderr.contains("set it or `exec`/`fmu`, not both"), "{}", refused.stderr);
    assert!(!out.join("run.mcap").exists(), "nothing was started or written");
}

/// A run of scenario 1, `seconds` long and paced at `realtime`, listening at `locator(port)`
/// (for its first controller when `remote`, else for standbys), and the Rust example started
/// on the other host with the run key.
struct ListeningRun {
    dir: TestDir,
    host: OtherHost,
    at: String,
    run_id: String,
    live: Live,
    remote: Child,
}

impl ListeningRun {
    fn start(tag: &str, port: u16, seconds: f64, realtime: &str, remote: bool) -> Self {
        let exe = rust_example();
        let dir = TestDir::new(&format!("remote-{tag}"));
        let scenario = short_scenario(&dir, "listening.toml", seconds, remote);
        let host = OtherHost::create(tag);
        let (at, run_key) = (locator(port), key(0x33));
        let run_id = format!("remote-{tag}-{}", std::process::id());
        let extra = ["--realtime", realtime, "--run-id", &run_id];
        let live = listening_run(&scenario, &dir.join("run"), &at, &run_key, &extra);
        let remote = host.start(&exe, &["--connect", &at, "--key", &run_key]);
        Self { dir, host, at, run_id, live, remote }
    }

    /// `ballbot swap <run> --to <instance>`, which must succeed.
    fn swap_to(&self, instance: u64) {
        run(&["swap", &self.run_id, "--to", &instance.to_string()]).assert_ok("ballbot swap --to");
    }

    /// Cuts the link for one second: the supervisor's end of the veth pair down, then up.
    fn cut_link(&self) {
        ip(&["link", "set", &self.host.veth, "down"]);
        std::thread::sleep(Duration::from_secs(1));
        ip(&["link", "set", &self.host.veth, "up"]);
    }

    /// Waits for the run and the remote to end, both successfully, with nothing left on either
    /// host; the run's log.
    fn finish(self) -> Log {
        let (status, stderr) = self.live.finish(Duration::from_secs(60));
        assert!(status.success(), "the run failed:\n{stderr}");
        let done = finished(self.remote, Duration::from_secs(30));
        assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
        assert_eq!(self.host.processes().trim(), "", "nothing left on the controller's host");
        assert_eq!(proxies_of(&self.run_id), Vec::<u32>::new(), "no proxy left on the run's host");
        Log::read(&self.dir.join("run/run.mcap"))
    }
}

#[test]
fn without_remote_true_a_remote_is_a_standby_that_ps_lists_and_swap_to_makes_active() {
    let _turn = serial();
    let run = ListeningRun::start("sb", 4, 6.0, "2", false);
    let standby = remote_standby(&run.run_id, &[], Duration::from_secs(20));
    let listed = format!("attached: remote: lqr-example (Rust) via {}", run.at);
    assert_eq!(standby.3, listed, "{standby:?}");
    let rows = ps(&run.run_id);
    let first = rows.iter().find(|r| r.0 == "controller" && r.2 == "active");
    assert_eq!(first.map(|r| r.1), Some(100), "the scenario's own controller is active: {rows:?}");
    run.swap_to(standby.1);
    let rows = ps(&run.run_id);
    assert!(rows.iter().any(|r| r.1 == standby.1 && r.2 == "active"), "{rows:?}");
    let log = run.finish();
    assert_eq!(log.of("/truth").len(), 6_001, "the whole run");
    assert!(log.events_of(bus::samples::EventKind::Fallback).is_empty(), "no step fell back");
    assert_eq!(active_stretches(&log), vec![100, standby.1], "local, then the remote");
}

#[test]
fn after_a_link_cut_the_run_falls_back_and_the_rejoined_remote_takes_over_after_swap_to() {
    let _turn = serial();
    let run = ListeningRun::start("cut", 3, 10.0, "1", false);
    let first = remote_standby(&run.run_id, &[], Duration::from_secs(20)).1;
    run.swap_to(first);
    std::thread::sleep(Duration::from_millis(500));
    run.cut_link();
    let again = remote_standby(&run.run_id, &[first], Duration::from_secs(20)).1;
    run.swap_to(again);
    let log = run.finish();
    assert_eq!(log.of("/truth").len(), 10_001, "the cut did not end the run");
    let fallbacks = log.events_of(bus::samples::EventKind::Fallback);
    assert!(!fallbacks.is_empty(), "the cut's steps fell back");
    let faults = log.events_of(bus::samples::EventKind::ComponentFault);
    assert!(faults.iter().any(|e| e.2 == first), "the cut remote's fault: {faults:?}");
    // The remote, the scenario's controller restarted in its place, the rejoined remote.
    let actives = active_stretches(&log);
    assert_eq!(actives, vec![100, first, 101, again], "{actives:?}");
    let last = log.of("/command").last().unwrap().u64("sender").unwrap();
    assert_eq!(last, again, "the last command is the rejoined remote's");
    let commanded = log.steps("/command").len() + fallbacks.len();
    assert_eq!(commanded, 10_000, "every step commanded by a controller or the fallback");
}

#[test]
fn with_remote_true_a_link_cut_restarts_the_proxy_and_the_remote_takes_over_again_by_itself() {
    let _turn = serial();
    let run = ListeningRun::start("rcut", 5, 10.0, "1", true);
    let remote = format!("remote: lqr-example (Rust) via {}", run.at);
    let active = |instance: u64| {
        let end = Instant::now() + Duration::from_secs(20);
        while !ps(&run.run_id).iter().any(|r| r.1 == instance && r.2 == "active" && r.3 == remote) {
            assert!(Instant::now() < end, "{instance} never active: {:?}", ps(&run.run_id));
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    active(100);
    std::thread::sleep(Duration::from_millis(500));
    run.cut_link();
    active(101);
    let log = run.finish();
    assert_eq!(log.of("/truth").len(), 10_001, "the cut did not end the run");
    let fallbacks = log.events_of(bus::samples::EventKind::Fallback);
    assert!(!fallbacks.is_empty(), "the cut's steps fell back");
    let faults = log.events_of(bus::samples::EventKind::ComponentFault);
    assert!(faults.iter().any(|e| e.2 == 100), "the cut proxy's fault: {faults:?}");
    assert_eq!(active_stretches(&log), vec![100, 101], "the remote, then its restarted proxy");
    let commanded = log.steps("/command").len() + fallbacks.len();
    assert_eq!(commanded, 10_000, "every step commanded by the remote or the fallback");
}

/// The samples of `topic` as bits, without the instance ids (`sender`, `active_controller`,
/// the tick's `source`), which differ between an attached standby and a controller the
/// supervisor started.
fn physics_without_instances(log: &Log, topic: &str) -> Vec<Vec<(String, Vec<u64>)>> {
    let instance = |name: &str| ["sender", "active_controller", "source"].contains(&name);
    let bits = |m| bits(m).into_iter().filter(|(name, _)| !instance(name)).collect();
    log.of(topic).iter().map(bits).collect()
}

/// The first step at which `instance` is the active one (`/tick`).
fn first_active_step(log: &Log, instance: u64) -> u64 {
    let tick =
        log.of("/tick").into_iter().find(|t| t.u64("active_controller").ok() == Some(instance));
    tick.and_then(|t| t.step().ok()).unwrap_or_else(|| panic!("{instance} was never active"))
}

#[test]
fn two_remotes_join_one_run_as_standbys_and_each_commands_after_its_swap_to() {
    let _turn = serial();
    let run = ListeningRun::start("two", 6, 10.0, "1", false);
    let script = "cli/tests/python/remote_pd_eso.py";
    let python =
        run.host.start(Path::new("/usr/bin/env"), &["python3", script, &run.at, &key(0x33)]);
    let rust = remote_standby(&run.run_id, &[], Duration::from_secs(20));
    let py = remote_standby(&run.run_id, &[rust.1], Duration::from_secs(20));
    let (rust, py) = if rust.3.contains("Rust") { (rust, py) } else { (py, rust) };
    assert!(rust.3.contains("lqr-example (Rust)") && !py.3.contains("Rust"), "{rust:?} {py:?}");
    let rows = ps(&run.run_id);
    let standbys =
        rows.iter().filter(|r| r.3.starts_with("attached: remote: ") && r.2 == "standby");
    assert_eq!(standbys.count(), 2, "ps lists both remotes: {rows:?}");
    run.swap_to(rust.1);
    std::thread::sleep(Duration::from_secs(1));
    run.swap_to(py.1);
    std::thread::sleep(Duration::from_millis(500));
    // The Rust remote, a standby now, exits (killed): the active Python one does not notice.
    let mut rust_remote = run.remote;
    rust_remote.kill().unwrap();
    rust_remote.wait().unwrap();
    let ListeningRun { dir, host, run_id, live, .. } = run;
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "the run failed:\n{stderr}");
    let done = finished(python, Duration::from_secs(30));
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    assert_eq!(host.processes().trim(), "", "nothing left on the controllers' host");
    assert_eq!(proxies_of(&run_id), Vec::<u32>::new(), "no proxy left on the run's host");
    assert!(stderr.matches("remote controller ").count() >= 2, "{stderr}");

    let log = Log::read(&dir.join("run/run.mcap"));
    assert_eq!(log.of("/truth").len(), 10_001, "the whole run");
    assert!(log.events_of(bus::samples::EventKind::Fallback).is_empty(), "no step fell back");
    assert_eq!(active_stretches(&log), vec![100, rust.1, py.1], "local, Rust, Python");
    // The same run on one host, the two controllers swapped in by the scenario at the same
    // steps: the physical channels are the same bits, so each remote commanded what its law
    // computes.
    let (to_rust, to_py) = (first_active_step(&log, rust.1), first_active_step(&log, py.1));
    let exe = rust_example();
    let local = scenario_variant(&dir, "local.toml", "rest_to_rest", |t| {
        t.insert("duration_s".into(), 10.0.into());
        let swap = |step: u64, exec: &[&str]| {
            let mut event = toml::Table::new();
            event.insert("at".into(), (step as f64 * 1e-3).into());
            let exec = exec.iter().map(|a| toml::Value::from(*a)).collect();
            event.insert("exec".into(), toml::Value::Array(exec));
            toml::Value::Table(event)
        };
        let events = [
            swap(to_rust, &[exe.to_str().unwrap()]),
            swap(to_py, &["python3", "examples/python/pd_eso.py"]),
        ];
        t.insert("events".into(), toml::Value::Array(events.to_vec()));
    });
    run_scenario(&local, &dir.join("local"), &[]).assert_ok("the local run with the swaps");
    let reference = Log::read(&dir.join("local/run.mcap"));
    assert_eq!(active_stretches(&reference).len(), 3, "the scenario's controller and two swaps");
    for topic in PHYSICAL {
        let (a, b) =
            (physics_without_instances(&log, topic), physics_without_instances(&reference, topic));
        assert_eq!(a.len(), b.len(), "{topic}: sample count");
        let differs = a.iter().zip(&b).position(|(x, y)| x != y);

        assert_eq!(
            differs, None,
            "{topic} differs from the local run (swaps at {to_rust}, {to_py})"
        );
    }
}

#[test]
fn with_remote_true_a_remote_that_never_rejoins_leaves_the_run_to_the_policy_to_its_end() {
    let _turn = serial();
    let mut run = ListeningRun::start("gone", 7, 8.0, "1", true);
    let remote = format!("remote: lqr-example (Rust) via {}", run.at);
    let end = Instant::now() + Duration::from_secs(20);
    while !ps(&run.run_id).iter().any(|r| r.1 == 100 && r.2 == "active" && r.3 == remote) {
        assert!(Instant::now() < end, "the remote never active: {:?}", ps(&run.run_id));
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    // The link is cut, and the remote dies meanwhile: nothing will rejoin.
    ip(&["link", "set", &run.host.veth, "down"]);
    run.remote.kill().unwrap();
    run.remote.wait().unwrap();
    std::thread::sleep(Duration::from_secs(1));
    ip(&["link", "set", &run.host.veth, "up"]);
    let (status, stderr) = run.live.finish(Duration::from_secs(90));
    assert!(status.success(), "the run failed:\n{stderr}");
    assert!(stderr.contains("the steps go on under the timing policy"), "{stderr}");
    let summary = std::fs::read_to_string(run.dir.join("run/summary.json")).expect("a summary");
    assert!(summary.contains("\"faults\""), "{summary}");
    assert_eq!(run.host.processes().trim(), "", "nothing left on the controller's host");
    assert_eq!(proxies_of(&run.run_id), Vec::<u32>::new(), "no proxy left on the run's host");

    let log = Log::read(&run.dir.join("run/run.mcap"));
    assert_eq!(log.of("/truth").len(), 8_001, "the whole run, to its end time");
    let fallbacks = log.events_of(bus::samples::EventKind::Fallback);
    let commanded = log.steps("/command").len() + fallbacks.len();
    assert_eq!(commanded, 8_000, "every step commanded by the remote or the fallback");
    // The restarted proxy never joined: from the cut on, the fallback commanded every step.
    let last_command = *log.steps("/command").last().unwrap();
    assert!(fallbacks.len() as u64 >= 8_000 - last_command - 1, "{} fallbacks", fallbacks.len());
    assert!(last_command < 4_000, "the remote commanded until the cut only: {last_command}");
    let infos = log.events_of(bus::samples::EventKind::Info);
    let told = infos.iter().find(|e| e.3.contains("the steps go on under the timing policy"));
    assert!(told.is_some_and(|e| e.2 == 101), "the event names the restarted proxy: {infos:?}");
}
