//! Helpers for the tests of this crate and of the crates that read its files (feature
//! `testing`): a scratch folder, the samples of a synthetic step, and the rule for tests that
//! need an outside tool.

use std::path::PathBuf;
use std::process::Command as Process;

use samples::{
    Admission, Command, ControlKind, ControlRequest, Estimate, Event, EventKind, Go, Header,
    InstanceId, JoinRequest, Measurement, PlannerTiming, PlantTruth, Reference, StepTiming, Stop,
    Tick,
};

use crate::Sample;

/// A fresh directory for one test's files, removed when the test passes (kept on failure).
pub struct TestDir(pub PathBuf);

impl TestDir {
    /// Creates `$TMPDIR/ballbot-<name>-<pid>`.
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("ballbot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create test dir");
        Self(dir)
    }

    /// A path inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn header(step: u64, sender: u64) -> Header {
    Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId(sender) }
}

/// One sample of every channel for step `k`, with values that differ per field and step.
pub fn samples_of_step(k: u64) -> Vec<Sample> {
    let f = |i: usize| k as f64 * 0.01 + i as f64 * 0.1 + 1.0 / 3.0;
    let arr = |n: usize, o: usize| -> Vec<f64> { (0..n).map(|i| f(i + o)).collect() };
    let a3 = |o| <[f64; 3]>::try_from(arr(3, o)).unwrap();
    let a4 = |o| <[f64; 4]>::try_from(arr(4, o)).unwrap();
    let a5 = |o| <[f64; 5]>::try_from(arr(5, o)).unwrap();
    let mut samples = vec![
        Sample::from(Tick {
            header: header(k, 2),
            tau_v: a3(0),
            source: InstanceId(3),
            active_controller: InstanceId(3),
        }),
        Go {
            header: header(k, 1),
            active_controller: InstanceId(3),
            active_pid: 4242 + k,
            decided: k % 2,
            tau_v: a3(20),
            source: InstanceId(1),
        }
        .into(),
        Measurement { header: header(k, 2), y: a5(1), applied_tau_v: a3(2) }.into(),
        PlantTruth {
            header: header(k, 2),
            q: a5(3),
            dq: a5(4),
            tau: a3(5),
            push: a3(6),
            energy: f(7),
            disturbance: a4(8),
        }
        .into(),
        Estimate { header: header(k, 4), q: a5(9), dq: a5(10), disturbance: a4(11) }.into(),
        Reference {
            header: header(k, 5),
            q: a5(12),
            dq: a5(13),
            ddq: a5(14),
            tau_ff: a3(15),
            obstacle_count: k % 5,
            obstacle_normal: <[f64; 8]>::try_from(arr(8, 22)).unwrap(),
            obstacle_offset: a4(23),
            obstacle_speed: a4(24),
            obstacle_disc: <[f64; 20]>::try_from(arr(20, 25)).unwrap(),
        }
        .into(),
        Command {
            header: header(k, 3),
            tau_v: a3(16),
            tau: a3(17),
            nominal_tau_v: a3(18),
            barrier: -f(19),
            flags: k % 8,
            active_rows: (k % 3) << 32 | k % 16,
            obstacle_multiplier: a4(25),
            obstacle_margin: a4(26),
        }
        .into(),
        StepTiming { header: header(k, 1), stage_ns: [k, 2 * k, 3 * k, u64::MAX - k], step_ns: 7 }
            .into(),
    ];
    if k.is_multiple_of(10) {
        let solve_ns = u64::MAX - 3 * k;
        samples.push(PlannerTiming { header: header(k, 5), cycle: k / 10, solve_ns }.into());
        let text = format!("step {k}: deadline missed by the estimator (ä)");
        samples
            .push(Event::new(header(k, 1), EventKind::DeadlineMiss, InstanceId(4), &text).into());
    }
    if k % 10 == 5 {
        let swap = ControlRequest::new(header(k, 9), ControlKind::Swap, "pd-eso").expect("fits");
        samples.push(swap.into());
        samples.push(Stop { header: header(k, 1), target: InstanceId(3) }.into());
        samples.push(JoinRequest::new(header(k, 101), 1, 4242, "python3 mine.py").into());
        let omega = std::array::from_fn(|i| f(20) + i as f64);
        let admission = Admission {
            header: header(k, 1),
            instance: InstanceId(101),
            admitted: 1,
            omega,
            ..Default::default()
        };
        samples.push(admission.with_text("ok").into());
    }
    samples
}

/// Whether `program` runs (`program --version` succeeds).
pub fn have(program: &str) -> bool {
    Process::new(program).arg("--version").output().is_ok_and(|o| o.status.success())
}

/// Whether the calling test can run with `tool` (what it needs and how to install it), which
/// is `available` or not. Without it the test is skipped (the caller returns on `false`) with a
/// message, unless the environment variable `CI` is set and not empty: then this panics, so
/// that a CI run without the tool fails instead of passing untested.
pub fn require_tool(tool: &str, available: bool) -> bool {
    if available {
        return true;
    }
    // The test harness names each test's thread after the test.
    let test = std::thread::current().name().unwrap_or("this test").to_owned();
    if std::env::var_os("CI").is_some_and(|v| !v.is_empty()) {
        panic!("{test} needs {tool}, which is missing; CI is set, so the test cannot be skipped");
    }
    eprintln!("\n\n*** SKIPPED {test}: needs {tool}, which is missing ***\n");
    false
}

/// Root, for [`require_tool`] (a test that gives a file to another user).
pub const ROOT: &str = "root (only root can give a file to another user)";

/// The `rerun` CLI, for [`require_tool`].
pub const RERUN_CLI: &str = "the `rerun` CLI (pip install rerun-sdk==0.36.3)";
