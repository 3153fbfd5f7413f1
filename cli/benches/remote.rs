//! A controller across the link, measured: the step time of scenario 1 (multi-process, MCAP
//! on) with the Rust LQR example as a local `exec` controller against the same example joined
//! over zenoh (`ballbot run --listen`, `lqr-example --connect`) on the loopback interface,
//! alternating the two so that they share the machine's load; then the round trip of the link
//! alone: a `link::Peer` sending each step's input to a `link::Remote` in this process that
//! answers at once (encoding, HMAC-SHA256 both ways, zenoh over TCP), no lockstep around it.
//!
//! `cargo bench -p cli --bench remote [-- REPETITIONS]` (default 5; needs
//! `cargo build --release -p lqr-example`). Prints medians and writes them to
//! `docs/bench/remote.json`: `local_us`, `remote_us`, `ratio`, `added_us`, `round_trip_p50_us`,
//! `round_trip_p99_us`, `runs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::record::{Record, command_line};
use common::{median, root, us_per_step};
use link::{Input, Limits, Listener, Output, Remote, RunKey};

/// Steps of the link-alone round trip per repetition.
const ROUND_TRIPS: usize = 5_000;

/// The run key of every run here (the supervisor and the remote read it from the environment).
fn key() -> String {
    "5a".repeat(32)
}

/// Scenario 1 with `[controller] key = value`, written into `dir` as `name`.
fn scenario_with(dir: &Path, name: &str, key: &str, value: toml::Value) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/rest_to_rest.toml")).unwrap();
    let mut table: toml::Table = toml::from_str(&text).unwrap();
    let controller = table.entry("controller").or_insert(toml::Value::Table(Default::default()));
    controller.as_table_mut().unwrap().insert(key.into(), value);
    let path = dir.join(name);
    std::fs::write(&path, toml::to_string(&table).unwrap()).unwrap();
    path
}

/// Scenario 1 with `[controller] exec = [lqr]`, written into `dir`.
fn local_scenario(dir: &Path, lqr: &str) -> PathBuf {
    scenario_with(dir, "local.toml", "exec", toml::Value::Array(vec![lqr.into()]))
}

/// Microseconds per step of scenario 1 (`[controller] remote = true`, written into `dir`) with
/// `lqr` joined from across `locator`.
fn remote_us_per_step(dir: &Path, lqr: &str, locator: &str, out: &Path) -> f64 {
    let mut remote = Command::new(lqr)
        .args(["--connect", locator, "--key", &key()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start lqr-example --connect");
    let scenario = scenario_with(dir, "remote.toml", "remote", true.into());
    let scenario = scenario.to_str().unwrap();
    // SAFETY: no other thread reads or writes the environment while this one sets it.
    unsafe { std::env::set_var(link::KEY_ENV, key()) };
    let us = us_per_step(&[scenario, "--listen", locator], out);
    // SAFETY: as above.
    unsafe { std::env::remove_var(link::KEY_ENV) };
    assert!(remote.wait().expect("wait for lqr-example").success(), "the remote failed");
    us
}

/// Microseconds of each of [`ROUND_TRIPS`] steps of the link alone on `locator`.
fn round_trips(locator: &str) -> Vec<f64> {
    let run = format!("bench-link-{}", std::process::id());
    let listener =
        Listener::open(locator, RunKey::parse(&key()).unwrap(), &run, protocol::PROTOCOL_VERSION)
            .expect("listen");
    let remote = Remote::new(locator, Some(&key())).expect("the key");
    let answering = std::thread::spawn(move || {
        remote
            .serve(
                "echo",
                protocol::PROTOCOL_VERSION,
                |_| {},
                |input: &Input| {
                    Ok::<_, std::convert::Infallible>(Output::torques(input.applied_tau_v))
                },
            )
            .expect("serve");
    });
    let mut peer = listener
        .accept(Duration::from_secs(30), |r| panic!("refused: {}", r.reason))
        .unwrap_or_else(|e| panic!("accept: {e}"));
    let limits = Limits {
        period: 1e-3,
        theta_max: 0.1,
        tau_max: 10.0,
        omega: [0.0; 9],
        params: model::Params::default(),
    };
    let mut times = Vec::with_capacity(ROUND_TRIPS);
    for step in 0..ROUND_TRIPS as u64 {
        let input = Input {
            step,
            time: step as f64 * 1e-3,
            estimate: Default::default(),
            reference: Default::default(),
            applied_tau_v: [step as f64, 0.0, 0.0],
            limits,
            taking_over: false,
        };
        let start = Instant::now();
        let output = peer.step(&input, Duration::from_secs(1)).expect("a round trip");
        times.push(start.elapsed().as_secs_f64() * 1e6);
        assert_eq!(output.tau_v[0], step as f64, "the answer of another step");
    }
    peer.bye().expect("bye");
    answering.join().expect("the remote");
    times
}

/// The `q`-quantile of `v`.
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let repetitions = common::repetitions(5);
    let dir = std::env::temp_dir().join(format!("ballbot-bench-remote-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let lqr = common::lqr_example();
    let local = local_scenario(&dir, &lqr);
    let port = 30_000 + (std::process::id() % 20_000) as u16;
    let (mut local_us, mut remote_us, mut p50, mut p99) = (vec![], vec![], vec![], vec![]);
    for repetition in 0..repetitions {
        let locator = format!("tcp/127.0.0.1:{}", port + 2 * repetition as u16);
        local_us.push(us_per_step(&[local.to_str().unwrap()], &dir.join("out")));
        remote_us.push(remote_us_per_step(&dir, &lqr, &locator, &dir.join("out")));
        let trips = round_trips(&format!("tcp/127.0.0.1:{}", port + 2 * repetition as u16 + 1));
        p50.push(quantile(trips.clone(), 0.5));
        p99.push(quantile(trips, 0.99));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let show = |v: &[f64]| v.iter().map(|x| format!("{x:.1}")).collect::<Vec<_>>().join(", ");
    let (local, remote) = (median(local_us.clone()), median(remote_us.clone()));
    let (p50_m, p99_m) = (median(p50.clone()), median(p99.clone()));
    println!("scenario 1, multi-process with MCAP, lqr-example, {repetitions} runs each, medians:");
    println!("  local exec           {local:7.1} us/step   [{}]", show(&local_us));
    println!("  across the link      {remote:7.1} us/step   [{}]", show(&remote_us));
    println!("  ratio {:.1}x, the link adds {:.1} us per step", remote / local, remote - local);
    println!("the link alone, {ROUND_TRIPS} round trips per run (loopback TCP):");
    println!("  p50 {p50_m:.1} us [{}], p99 {p99_m:.1} us [{}]", show(&p50), show(&p99));
    let mut record = Record::new("remote");
    record.figure("runs", repetitions.to_string());
    record.figure("local_us", format!("{local:.1}"));
    record.figure("remote_us", format!("{remote:.1}"));
    record.figure("ratio", format!("{:.1}", remote / local));
    record.figure("added_us", format!("{:.1}", remote - local));
    record.figure("round_trip_p50_us", format!("{p50_m:.1}"));
    record.figure("round_trip_p99_us", format!("{p99_m:.1}"));
    record.write(&command_line("cli", "remote"));
}
