//! Wall time per lockstep step of scenario 1 (1 kHz, 25 000 steps), multi-process against
//! in-process, with and without MCAP logging (issue 5, "Measure"). Runs `ballbot run` as a
//! user would (`--rerun off`), alternating the four configurations so that they share the
//! machine's load, and prints the median over the repetitions of each.
//!
//! `cargo bench -p supervisor --bench lockstep [-- REPETITIONS]` (default 5). The wall time is
//! the summary's `wall_time_s`: the lockstep from the first tick to the last step, without
//! process start-up and planning.

use std::path::Path;
use std::process::Command;

/// One configuration: its name and extra `ballbot run` arguments.
const CONFIGS: [(&str, &[&str]); 4] = [
    ("multi-process, MCAP", &[]),
    ("multi-process, no MCAP", &["--no-mcap"]),
    ("in-process, MCAP", &["--in-process"]),
    ("in-process, no MCAP", &["--in-process", "--no-mcap"]),
];

/// Microseconds per step of one run.
fn run_once(extra: &[&str], out: &Path) -> f64 {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let output = Command::new(env!("CARGO_BIN_EXE_ballbot"))
        .current_dir(&root)
        .args(["run", "scenarios/rest_to_rest.toml", "--rerun", "off", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("run ballbot");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let wall = summary["wall_time_s"].as_f64().unwrap();
    let steps = summary["steps"].as_f64().unwrap() + 1.0;
    wall / steps * 1e6
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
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
    println!("  multi-process / in-process (no MCAP): {:.1}x", medians[1] / medians[3]);
}
