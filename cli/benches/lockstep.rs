//! Wall time per lockstep step of scenario 1 (1 kHz, 25 000 steps), multi-process against
//! in-process, without MCAP logging, with it (uncompressed, the default) and with zstd chunks.
//! Runs `ballbot run` as a user would (`--rerun off`), alternating the configurations so that
//! they share the machine's load, and prints the median over the repetitions of each.
//!
//! `cargo bench -p cli --bench lockstep [-- REPETITIONS]` (default 5). The wall time is
//! the summary's `wall_time_s`: the lockstep from the first tick to the last step, without
//! process start-up and planning.

use std::path::Path;

/// One configuration: its name and extra `ballbot run` arguments.
const CONFIGS: [(&str, &[&str]); 6] = [
    ("multi-process, MCAP", &[]),
    ("multi-process, no MCAP", &["--no-mcap"]),
    ("in-process, MCAP", &["--in-process"]),
    ("in-process, no MCAP", &["--in-process", "--no-mcap"]),
    ("multi-process, MCAP zstd", &["--mcap-zstd"]),
    ("in-process, MCAP zstd", &["--in-process", "--mcap-zstd"]),
];

mod common;

use common::{median, us_per_step};

/// Microseconds per step of one run of scenario 1.
fn run_once(extra: &[&str], out: &Path) -> f64 {
    let mut args = vec!["scenarios/rest_to_rest.toml"];
    args.extend(extra);
    us_per_step(&args, out)
}

fn main() {
    let repetitions: usize =
        std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(5).max(1);
    let out = std::env::temp_dir().join(format!("ballbot-bench-{}", std::process::id()));
    let mut times = vec![Vec::new(); CONFIGS.len()];
    for _ in 0..repetitions {
        for (i, (_, extra)) in CONFIGS.iter().enumerate() {
            times[i].push(run_once(extra, &out));
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let medians: Vec<f64> = times.iter().map(|t| median(t.clone())).collect();
    println!("scenario 1 (rest_to_rest), 25001 steps of 1 ms, {repetitions} runs each, medians:");
    for ((name, _), (m, t)) in CONFIGS.iter().zip(medians.iter().zip(&times)) {
        let all: Vec<String> = t.iter().map(|x| format!("{x:.1}")).collect();
        println!("  {name:<24} {m:7.1} us/step  {:6.1}x real time   [{}]", 1e3 / m, all.join(", "));
    }
    let cost = |with: f64, without: f64| (with / without - 1.0) * 100.0;
    println!(
        "  MCAP logging costs {:+.1} % multi-process, {:+.1} % in-process",
        cost(medians[0], medians[1]),
        cost(medians[2], medians[3])
    );
    println!(
        "  MCAP logging with zstd costs {:+.1} % multi-process, {:+.1} % in-process",
        cost(medians[4], medians[1]),
        cost(medians[5], medians[3])
    );
    println!("  multi-process / in-process (no MCAP): {:.1}x", medians[1] / medians[3]);
}
