//! What the co-simulation benchmarks share: running `ballbot run` and taking medians (each
//! bench uses part of it).

#![allow(dead_code)]

pub mod record;
pub mod ring;

use std::path::Path;
use std::process::Command;

/// The workspace root, the runs' working directory.
pub fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One `ballbot run` as the benchmarks see it.
pub struct RunFigures {
    /// Microseconds per lockstep step, from the summary's `wall_time_s` (the lockstep alone,
    /// without start-up and planning).
    pub us_per_step: f64,
    /// Times the lockstep waited for the MCAP writer (0 without MCAP).
    pub log_waits: u64,
    /// The summary's start-up in milliseconds: `startup_s`, then its parts in the order of
    /// [`STARTUP_PARTS`].
    pub startup_ms: [f64; 6],
}

/// The parts of `summary.json`'s `startup`, in order.
pub const STARTUP_PARTS: [&str; 5] = ["launch_s", "planning_s", "outputs_s", "spawn_s", "joins_s"];

/// The figures of `ballbot run <args> --rerun off --out <out>`, from its `summary.json`.
pub fn run_figures(args: &[&str], out: &Path) -> RunFigures {
    let output = Command::new(env!("CARGO_BIN_EXE_ballbot"))
        .current_dir(root())
        .arg("run")
        .args(args)
        .args(["--rerun", "off", "--out"])
        .arg(out)
        .output()
        .expect("run ballbot");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let wall = summary["wall_time_s"].as_f64().unwrap();
    let steps = summary["steps"].as_f64().unwrap() + 1.0;
    let log_waits = summary["recording"]["backpressure_events"].as_u64().unwrap_or(0);
    let mut startup_ms = [summary["startup_s"].as_f64().unwrap() * 1e3; 6];
    for (ms, part) in startup_ms[1..].iter_mut().zip(STARTUP_PARTS) {
        *ms = summary["startup"][part].as_f64().unwrap() * 1e3;
    }
    RunFigures { us_per_step: wall / steps * 1e6, log_waits, startup_ms }
}

/// Microseconds per lockstep step of `ballbot run <args> --rerun off --out <out>`.
pub fn us_per_step(args: &[&str], out: &Path) -> f64 {
    run_figures(args, out).us_per_step
}

/// The median of `v`.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
}

/// The bench's repetitions: its first numeric argument (`cargo bench ... -- N`), else
/// `default`; at least 1.
pub fn repetitions(default: usize) -> usize {
    std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(default).max(1)
}

/// The path of the release build of the Rust LQR example (`examples/rust-lqr`), which the
/// benches run as an `exec` or remote controller; panics naming the build command if absent.
pub fn lqr_example() -> String {
    let lqr = root().join("target/release/lqr-example");
    assert!(lqr.exists(), "cargo build --release -p lqr-example first");
    lqr.to_str().unwrap().to_owned()
}
