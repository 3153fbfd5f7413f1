//! Helpers for tests that run `bus-echo` processes over real iceoryx2 shared memory.

// Each test binary uses a subset of these helpers.
#![allow(dead_code)]

use std::io::Read;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use bus::samples::{Event, EventKind, Header, InstanceId, Measurement, Stop, Tick};
use bus::{Bus, BusError, Publisher, RunId, SUPERVISOR_ROLE, Sample, Subscriber, Waiter, Wake};

/// Generous bound for a process to start, or a sample to arrive, on a loaded 2-core machine.
pub const PATIENCE: Duration = Duration::from_secs(10);

/// A fresh run id for one test.
pub fn fresh_run(tag: &str) -> RunId {
    RunId::new(&format!("t{tag}-{}", RunId::generate())).expect("valid run id")
}

/// A `bus-echo` child process, SIGKILLed and reaped if still running when dropped.
pub struct Echo(Option<Child>);

impl Echo {
    /// Starts `bus-echo <run> <instance> <mode>`.
    pub fn spawn(run: &RunId, instance: InstanceId, mode: &str) -> Self {
        Self::spawn_with(run, instance, mode, &[])
    }

    /// Starts `bus-echo <run> <instance> <mode>` with the environment variables `env` added.
    pub fn spawn_with(run: &RunId, instance: InstanceId, mode: &str, env: &[(&str, &str)]) -> Self {
        let child = Command::new(env!("CARGO_BIN_EXE_bus-echo"))
            .args([run.as_str(), &instance.to_string(), mode])
            .envs(env.iter().copied())
            .stdout(Stdio::piped())
            .spawn()
            .expect("bus-echo starts");
        Self(Some(child))
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.0.as_ref().expect("running").id()
    }

    /// Sends SIGKILL and reaps the process.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        let pid = self.0.as_ref().expect("running").id().to_string();
        let status = Command::new("kill").args(["-TERM", &pid]).status().expect("kill runs");
        assert!(status.success());
    }

    /// Waits up to `timeout` for the process to exit; its status, its stdout and how long the
    /// wait took, or `None` (the process is then killed) if it did not exit in time.
    pub fn finish(&mut self, timeout: Duration) -> Option<(ExitStatus, String, Duration)> {
        let mut child = self.0.take()?;
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(status) = child.try_wait().expect("try_wait") {
                let waited = start.elapsed();
                let mut out = String::new();
                child.stdout.take().expect("piped").read_to_string(&mut out).expect("stdout");
                return Some((status, out, waited));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
        let _ = child.wait();
        None
    }
}

impl Drop for Echo {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A supervisor's end of a run with one echoing plant process (instance 7): it publishes ticks
/// and receives the plant's measurements.
pub struct PlantEcho {
    /// The supervisor's membership (instance 99).
    pub bus: Bus,
    /// Ticks to the plant.
    pub ticks: Publisher<Tick>,
    /// Stops.
    pub stop: Publisher<Stop>,
    /// The plant's measurements.
    pub meas: Subscriber<Measurement>,
    /// Events (the plant's ready event).
    pub events: Subscriber<Event>,
    /// The plant process.
    pub echo: Echo,
}

impl PlantEcho {
    /// The echoing plant's instance.
    pub const PLANT: InstanceId = InstanceId(7);

    /// Opens a fresh run tagged `tag` as its supervisor and starts the plant.
    pub fn start(tag: &str) -> Self {
        let run = fresh_run(tag);
        let bus = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
        Self {
            ticks: bus.publisher().unwrap(),
            stop: bus.publisher().unwrap(),
            meas: bus.subscriber().unwrap(),
            events: bus.subscriber().unwrap(),
            echo: Echo::spawn(&run, Self::PLANT, "plant"),
            bus,
        }
    }

    /// Stops the plant after step `last` and checks that it exited cleanly.
    pub fn stop(mut self, last: Header) {
        self.stop.publish(&Stop { header: last, target: Stop::ALL }).unwrap();
        let (status, out, _) = self.echo.finish(PATIENCE).expect("the node exits after the stop");
        assert!(status.success());
        assert_eq!(out.trim(), "exit: Stopped");
    }
}

/// Joins `run` as `role` once its supervisor (another process, just started) has created the
/// run's doorbell page, waiting up to [`PATIENCE`] for it.
pub fn open_when_ready(run: &RunId, role: &str, instance: InstanceId) -> Bus {
    let start = Instant::now();
    loop {
        match Bus::open(run, role, instance) {
            Ok(bus) => return bus,
            Err(BusError::NoPage { .. } | BusError::NoSupervisor { .. })
                if start.elapsed() < PATIENCE =>
            {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => panic!("could not join run {run}: {e}"),
        }
    }
}

/// Waits (asleep on `waiter`) until `sub` has a sample, up to `timeout`.
pub fn recv<T: Sample>(
    waiter: &mut Waiter<'_>,
    sub: &Subscriber<T>,
    timeout: Duration,
) -> Option<T> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(sample) = sub.receive().expect("receive") {
            return Some(sample);
        }
        let left = deadline.checked_duration_since(Instant::now())?;
        assert_ne!(waiter.wait(left).expect("wait"), Wake::Terminate);
    }
}

/// Waits for the ready events (`ComponentStart`) of all nodes `instances`, in any order.
pub fn await_ready(waiter: &mut Waiter<'_>, events: &Subscriber<Event>, instances: &[InstanceId]) {
    let mut waiting = instances.to_vec();
    let deadline = Instant::now() + PATIENCE;
    while !waiting.is_empty() {
        let left = deadline.checked_duration_since(Instant::now());
        let event = left.and_then(|left| recv(waiter, events, left));
        let event = event.unwrap_or_else(|| panic!("nodes {waiting:?} never became ready"));
        if event.kind == EventKind::ComponentStart as u64 {
            waiting.retain(|&i| i != event.subject);
        }
    }
}
