//! Helpers of the co-simulation tests: running `ballbot`, writing scenario variants, reading the
//! run log, and watching and signalling the processes of a live run.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recording::{Message, read_records};

/// The workspace root (scenario paths in tests are relative to it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scenario file of the repository.
pub fn scenario(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}

/// `ballbot` with the workspace root as working directory.
pub fn ballbot() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ballbot"));
    command.current_dir(root()).stdin(Stdio::null());
    command
}

/// Runs of one test binary that measure wall time or kill processes take turns, so that they
/// do not slow each other down on a 2-core machine.
pub fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

pub use recording::testing::TestDir;

/// Writes scenario `base` with `edit` applied to its TOML table into `dir/<file>`.
pub fn scenario_variant(
    dir: &TestDir,
    file: &str,
    base: &str,
    edit: impl FnOnce(&mut toml::Table),
) -> PathBuf {
    let text = std::fs::read_to_string(scenario(base)).expect("read scenario");
    let mut table: toml::Table = toml::from_str(&text).expect("parse scenario");
    edit(&mut table);
    let path = dir.join(file);
    std::fs::write(&path, toml::to_string(&table).expect("serialize scenario")).unwrap();
    path
}

/// The indoor RRT* scenario (obstacles, tree, paths), `duration` s long, with a swap to LQR at
/// `swap_at` s (an `/event` to log).
pub fn indoor_with_a_swap(dir: &TestDir, duration: f64, swap_at: f64) -> PathBuf {
    scenario_variant(dir, "indoor.toml", "indoor_rrt", |t| {
        t.insert("duration_s".into(), duration.into());
        let mut swap = toml::Table::new();
        swap.insert("at".into(), swap_at.into());
        swap.insert("controller".into(), "lqr-3d".into());
        t.insert("events".into(), toml::Value::Array(vec![toml::Value::Table(swap)]));
    })
}

/// `table[section][key] = value`, creating the section.
pub fn set(table: &mut toml::Table, section: &str, key: &str, value: impl Into<toml::Value>) {
    let entry = table.entry(section).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    entry.as_table_mut().expect("a section").insert(key.to_owned(), value.into());
}

/// A scenario's `[[faults]]` array: `(step, kind)` pairs (`slow` steps take 150 ms longer).
pub fn injected(faults: &[(u64, &str)]) -> toml::Value {
    let table = |&(step, kind): &(u64, &str)| {
        let mut t = toml::Table::new();
        t.insert("step".to_owned(), toml::Value::Integer(step as i64));
        t.insert("kind".to_owned(), toml::Value::from(kind));
        if kind == "slow" {
            t.insert("ms".to_owned(), toml::Value::from(150.0));
        }
        toml::Value::Table(t)
    };
    toml::Value::Array(faults.iter().map(table).collect())
}

/// A finished `ballbot` process.
pub struct Finished {
    /// Exit status.
    pub status: ExitStatus,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Wall time from start to exit.
    pub wall: Duration,
}

impl Finished {
    /// Panics with the process's output unless it succeeded.
    pub fn assert_ok(&self, what: &str) {
        assert!(
            self.status.success(),
            "{what} failed ({}):\n{}\n{}",
            self.status,
            self.stdout,
            self.stderr
        );
    }
}

/// Runs `ballbot <args>` to completion.
pub fn run(args: &[&str]) -> Finished {
    let start = Instant::now();
    let output = ballbot().args(args).output().expect("start ballbot");
    Finished {
        status: output.status,
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        wall: start.elapsed(),
    }
}

/// `ballbot run <scenario> --out <out> --rerun off <extra...>`.
pub fn run_scenario(scenario: &Path, out: &Path, extra: &[&str]) -> Finished {
    let mut args = vec!["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(["--rerun", "off"]);
    args.extend(extra);
    run(&args)
}

/// The `summary.json` of a run.
pub fn summary(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// A run log read back with its schemas, by topic.
pub struct Log {
    /// Messages per MCAP topic, in file order.
    pub topics: BTreeMap<String, Vec<Message>>,
    /// The reader's warning (truncated file), if any.
    pub warning: Option<String>,
}

impl Log {
    /// Reads `path` (the whole file, or up to its last complete chunk).
    pub fn read(path: &Path) -> Self {
        let mut reader = read_records(path).expect("open the MCAP file");
        let mut topics: BTreeMap<String, Vec<Message>> = BTreeMap::new();
        for m in reader.by_ref() {
            topics.entry(m.topic.clone()).or_default().push(m);
        }
        Self { topics, warning: reader.warning().map(str::to_owned) }
    }

    /// The messages of `topic` (empty if none).
    pub fn of(&self, topic: &str) -> &[Message] {
        self.topics.get(topic).map_or(&[], Vec::as_slice)
    }

    /// Events of both event channels (`/event`, `/event/wall`) as `(step, kind, subject,
    /// text)`, in step order.
    pub fn events(&self) -> Vec<(u64, u64, u64, String)> {
        let mut events: Vec<_> = self
            .of("/event")
            .iter()
            .chain(self.of(bus::topic::WALL_EVENT_CHANNEL))
            .map(|m| {
                let text = m.text("text").unwrap().to_owned();
                (m.step().unwrap(), m.u64("kind").unwrap(), m.u64("subject").unwrap(), text)
            })
            .collect();
        events.sort_by_key(|e| e.0);
        events
    }

    /// Events of one kind.
    pub fn events_of(&self, kind: bus::samples::EventKind) -> Vec<(u64, u64, u64, String)> {
        self.events().into_iter().filter(|e| e.1 == kind as u64).collect()
    }

    /// The steps of `topic`'s messages, in file order.
    pub fn steps(&self, topic: &str) -> Vec<u64> {
        self.of(topic).iter().map(|m| m.step().unwrap()).collect()
    }
}

/// The largest tilt `sqrt(phi_x^2 + phi_y^2)` of the run's truth samples \[rad\].
pub fn max_tilt(log: &Log) -> f64 {
    let tilt = |m: &Message| {
        let q = m.f64s::<5>("q").unwrap();
        q[2].hypot(q[3])
    };
    log.of("/truth").iter().map(tilt).fold(0.0, f64::max)
}

/// How many of the run's commands carry `flag` (a bit of `bus::samples::command_flags`).
pub fn commands_flagged(log: &Log, flag: u64) -> usize {
    log.of("/command").iter().filter(|m| m.u64("flags").unwrap() & flag != 0).count()
}

/// The channels of the simulated robot, present in every run.
pub const PHYSICAL: [&str; 6] =
    ["/tick", "/measurement", "/truth", "/estimate", "/reference", "/command"];

/// Whether a log channel's content depends on the wall clock (its name ends in `/wall`).
pub fn is_wall_clock(channel: &str) -> bool {
    channel.ends_with("/wall")
}

/// Asserts that two logs hold the same messages, bit for bit, on every channel but the
/// wall-clock ones, `/event` included: what a run without faults must repeat.
pub fn assert_same_samples(a: &Log, b: &Log, what: &str) {
    let channels: std::collections::BTreeSet<&str> =
        a.topics.keys().chain(b.topics.keys()).map(String::as_str).collect();
    let compared: Vec<&str> = channels.into_iter().filter(|c| !is_wall_clock(c)).collect();
    for physical in PHYSICAL {
        assert!(compared.contains(&physical), "{what}: no {physical} channel");
    }
    assert_same_on(a, b, &compared, what);
}

/// Asserts that two logs hold bit-identical samples on the [`PHYSICAL`] channels (for runs
/// whose events differ by design, e.g. one with an intruder).
pub fn assert_same_physics(a: &Log, b: &Log, what: &str) {
    assert_same_on(a, b, &PHYSICAL, what);
}

fn assert_same_on(a: &Log, b: &Log, channels: &[&str], what: &str) {
    for &topic in channels {
        let (x, y) = (a.of(topic), b.of(topic));
        assert_eq!(x.len(), y.len(), "{what}: {topic} sample count");
        if PHYSICAL.contains(&topic) {
            assert!(!x.is_empty(), "{what}: {topic} is empty");
        }
        for (m, n) in x.iter().zip(y) {
            // Message equality compares f64 values; compare bits so that -0.0 and NaN count.
            assert_eq!(bits(m), bits(n), "{what}: {topic} differs at step {:?}", m.step());
        }
    }
}

/// Every field value of a message as bits.
pub fn bits(m: &Message) -> Vec<(String, Vec<u64>)> {
    use recording::FieldValue;
    m.fields
        .iter()
        .map(|(name, v)| {
            let words = match v {
                FieldValue::U64(x) => vec![*x],
                FieldValue::F64(x) => vec![x.to_bits()],
                FieldValue::F64s(x) => x.iter().map(|f| f.to_bits()).collect(),
                FieldValue::U64s(x) => x.clone(),
                FieldValue::Text(t) => t.bytes().map(u64::from).collect(),
            };
            (name.clone(), words)
        })
        .collect()
}

/// `ballbot ps <run>` as `(role, instance, state, controller)` rows.
pub fn ps(run_id: &str) -> Vec<(String, u64, String, String)> {
    let listed = run(&["ps", run_id]);
    listed.assert_ok("ballbot ps");
    listed
        .stdout
        .lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            (f[0].to_owned(), f[1].parse().unwrap(), f[3].to_owned(), f[4].to_owned())
        })
        .collect()
}

/// A `ballbot` process running in the background, its stderr read line by line.
pub struct Live {
    /// The process.
    pub child: Child,
    lines: Receiver<String>,
    /// Every stderr line seen so far.
    pub seen: Vec<String>,
}

impl Live {
    /// Starts `ballbot <args>`.
    pub fn start(args: &[&str]) -> Self {
        Self::start_with_env(args, &[])
    }

    /// Starts `ballbot <args>` with the environment variables `env` set.
    pub fn start_with_env(args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut child = ballbot()
            .args(args)
            .envs(env.iter().copied())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start ballbot");
        let (tx, lines) = channel();
        let stderr = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self { child, lines, seen: Vec::new() }
    }

    /// Starts `ballbot run <scenario> --out <out> --rerun off <extra...>` (as
    /// [`run_scenario`], in the background).
    pub fn run(scenario: &Path, out: &Path, extra: &[&str]) -> Self {
        let mut args = vec!["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(["--rerun", "off"]);
        args.extend(extra);
        Self::start(&args)
    }

    /// Waits for a stderr line containing `text`; returns it.
    pub fn wait_for(&mut self, text: &str, timeout: Duration) -> String {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(text) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "no line with `{text}` within {timeout:?}; got:\n{}",
                        self.seen.join("\n")
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("ballbot ended without `{text}`:\n{}", self.seen.join("\n"))
                }
            }
        }
    }

    /// The run id it printed.
    pub fn run_id(&mut self) -> String {
        let line = self.wait_for("run id ", Duration::from_secs(30));
        line.split_whitespace().nth(2).expect("run id <id>").to_owned()
    }

    /// Waits for the process to end; returns its status and the rest of its stderr.
    pub fn finish(mut self, timeout: Duration) -> (ExitStatus, String) {
        let end = Instant::now() + timeout;
        let status = loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                break status;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!("ballbot did not finish within {timeout:?}:\n{}", self.seen.join("\n"));
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
            self.seen.push(line);
        }
        (status, self.seen.join("\n"))
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The processes whose parent is `pid`, as `(pid, command line)`.
pub fn children(pid: u32) -> Vec<(u32, String)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(child) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{child}/stat")) else { continue };
        // Fields after the command name (which is in parentheses): state, ppid, ...
        let after = &stat[stat.rfind(')').map_or(0, |i| i + 1)..];
        let ppid = after.split_whitespace().nth(1).and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(pid) {
            let cmdline = std::fs::read(format!("/proc/{child}/cmdline")).unwrap_or_default();
            let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
            found.push((child, cmdline));
        }
    }
    found
}

/// The `ballbot node <role>` children of `pid`.
pub fn nodes(pid: u32, role: &str) -> Vec<u32> {
    let needle = format!("node {role} ");
    children(pid).into_iter().filter(|(_, c)| c.contains(&needle)).map(|(p, _)| p).collect()
}

/// Waits until `pid` has exactly one `ballbot node <role>` child; returns it.
pub fn node(pid: u32, role: &str, timeout: Duration) -> u32 {
    let end = Instant::now() + timeout;
    loop {
        if let [one] = nodes(pid, role)[..] {
            return one;
        }
        assert!(Instant::now() < end, "no single {role} process under {pid}: {:?}", children(pid));
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Whether process `pid` exists and is not a zombie.
pub fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        let after = &stat[stat.rfind(')').map_or(0, |i| i + 1)..];
        !matches!(after.split_whitespace().next(), Some("Z" | "X"))
    })
}

/// Sends `signal` (e.g. `KILL`, `STOP`) to `pid`.
pub fn signal(pid: u32, signal: &str) {
    let status = Command::new("kill").args(["-s", signal, &pid.to_string()]).status().unwrap();
    assert!(status.success(), "kill -s {signal} {pid}");
}

/// The random draws of one test (kill times, cut points), from a seeded generator so that a
/// failing run's draws can be replayed: the seed is the environment variable
/// `BALLBOT_TEST_SEED` if set, else derived from the clock. The draws repeat; where they land
/// in a live run still depends on its wall-clock pace.
pub struct TestRng(ChaCha8Rng);

impl TestRng {
    /// The generator of the calling test; prints `seed N: replay with BALLBOT_TEST_SEED=N`.
    pub fn seeded() -> Self {
        let seed = match std::env::var("BALLBOT_TEST_SEED") {
            Ok(text) => text
                .trim()
                .parse()
                .unwrap_or_else(|_| panic!("BALLBOT_TEST_SEED = {text:?} is not a u64")),
            Err(std::env::VarError::NotPresent) => {
                let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
                now.unwrap().as_nanos() as u64
            }
            Err(e) => panic!("BALLBOT_TEST_SEED: {e}"),
        };
        eprintln!("seed {seed}: replay with BALLBOT_TEST_SEED={seed}");
        Self(ChaCha8Rng::seed_from_u64(seed))
    }

    /// A number in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0.random()
    }
}

/// Whether a command exists on PATH and runs.
pub fn have(program: &str, args: &[&str]) -> bool {
    Command::new(program).args(args).output().is_ok_and(|o| o.status.success())
}
