//! Throughput of `ballbot sweep` (in process) on scenario 3 (`indoor_rrt.toml`, 40 s, RRT*
//! waypoints, the three controllers, the default variations with noise), on one thread and on
//! all cores, and from the one-thread rate the projected wall time of the robustness
//! study, 10 000 seeds x 3 controllers, on 1, 8 and 64 cores (shards scale without
//! communication: a shard needs nothing from another until the merge).
//!
//! `cargo bench -p cli --bench sweep [-- SEEDS [REPETITIONS]]` (default 4 seeds, 3
//! repetitions; medians printed, and written to `docs/bench/sweep.json`: `one_runs_s`,
//! `one_run_s`, `all_runs_s`, `cores`, `linear_pct`, `study_1_h`, `study_8_min`,
//! `study_64_min`, `seeds`, `runs`).

mod common;

use cli::commands::sweep::{Definition, NOISE_STD, Ranges, sweep};
use common::record::{Record, command_line};
use common::{median, root};
use indicatif::ProgressBar;
use sim::Scenario;
use std::time::Instant;

/// Runs per second of one sweep of `definition` on `threads` workers.
fn runs_per_second(definition: &Definition, threads: usize) -> f64 {
    let started = Instant::now();
    let result = sweep(definition, threads, &ProgressBar::hidden()).expect("sweep");
    let runs = result.runs.len() as f64;
    assert!(result.runs.iter().all(|r| r.result.is_some()), "every run completes");
    runs / started.elapsed().as_secs_f64()
}

fn main() {
    let numbers: Vec<u64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let seeds = numbers.first().copied().unwrap_or(4).max(1);
    let repetitions = numbers.get(1).copied().unwrap_or(3).max(1);
    let scenario = Scenario::load(&root().join("scenarios/indoor_rrt.toml")).expect("scenario 3");
    let definition = Definition {
        scenario,
        ranges: Ranges { noise: Some(NOISE_STD), ..Ranges::default() },
        controllers: ["hsmc-eso", "pd-eso", "lqr-3d"].map(String::from).to_vec(),
        first_seed: 1,
        seeds,
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (mut one, mut all) = (Vec::new(), Vec::new());
    for _ in 0..repetitions {
        one.push(runs_per_second(&definition, 1));
        all.push(runs_per_second(&definition, cores));
    }
    let (one, all) = (median(one), median(all));
    println!(
        "sweep of scenario 3 (indoor_rrt, 40 s at 1 kHz), {seeds} seeds x 3 controllers, \
         {repetitions} repetitions, medians:"
    );
    println!("  1 thread:   {one:.2} runs/s ({:.2} s per run)", 1.0 / one);
    println!(
        "  {cores} threads:  {all:.2} runs/s ({:.2} runs/s per core, {:.0} % of linear)",
        all / cores as f64,
        100.0 * all / (one * cores as f64)
    );
    let mut record = Record::new("sweep");
    record.figure("seeds", seeds.to_string());
    record.figure("runs", repetitions.to_string());
    record.figure("one_runs_s", format!("{one:.2}"));
    record.figure("one_run_s", format!("{:.2}", 1.0 / one));
    record.figure("all_runs_s", format!("{all:.2}"));
    record.figure("cores", cores.to_string());
    record.figure("linear_pct", format!("{:.0}", 100.0 * all / (one * cores as f64)));
    let study = 10_000.0 * 3.0;
    for n in [1, 8, 64] {
        let seconds = study / (one * n as f64);
        println!(
            "  10 000 seeds x 3 controllers on {n:>2} cores: {:6.2} h ({:.0} min)",
            seconds / 3600.0,
            seconds / 60.0
        );
        if n == 1 {
            record.figure("study_1_h", format!("{:.1}", seconds / 3600.0));
        } else {
            let digits = if seconds < 600.0 { 1 } else { 0 };
            record.figure(format!("study_{n}_min"), format!("{:.*}", digits, seconds / 60.0));
        }
    }
    record.write(&command_line("cli", "sweep"));
}
