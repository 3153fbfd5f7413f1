//! Wall time per lockstep step of scenario 1 (1 kHz, 25 000 steps), multi-process against
//! in-process, without MCAP logging, with it (uncompressed, the default) and with zstd chunks.
//! Runs `ballbot run` as a user would (`--rerun off`), alternating the configurations so that
//! they share the machine's load (in reverse order every other repetition, so that neither run
//! of a pair compared below always goes first), each after the file system has written out
//! what the runs before left in memory (`sync`: an MCAP file's pages are written back seconds
//! after its run, during a later one), and prints the median over the repetitions of each, the
//! lockstep's waits for the MCAP writer, and the cost of logging as the median of the ratios of
//! runs made back to back. Each repetition also drives a ring of 3 processes on one core that
//! only hand a sample on (`common::ring`, sleeping and yielding as the lockstep's processes
//! do), so that the multi-process step is compared with its floor, ring of 3 + in-process
//! step, from runs of the same moment.
//!
//! `cargo bench -p cli --bench lockstep [-- REPETITIONS]` (default 15, about a minute). The
//! wall time is the summary's `wall_time_s`: the lockstep from the first tick to the last step,
//! without process start-up and planning; the start-up to the first step (`startup_s` and its
//! parts) is printed per configuration too. Every printed median is also written to
//! `docs/bench/lockstep.json`, named by the configuration's key (`mp_mcap_us`, `ip_us`,
//! `mp_mcap_x` real time, `mp_mcap_startup_ms`, `mp_mcap_spawn_s_ms`, ...), with the costs
//! (`mcap_mp_pct`, `zstd_ip_pct`, ...), `mp_over_ip` and the floors (`ring_bus_us`,
//! `floor_bus_ratio`, `ring_yield_us`, `floor_yield_ratio`).

use std::path::Path;

/// One configuration: its name, extra `ballbot run` arguments and its key in the figures file.
const CONFIGS: [(&str, &[&str], &str); 6] = [
    ("multi-process, MCAP", &[], "mp_mcap"),
    ("multi-process, no MCAP", &["--no-mcap"], "mp"),
    ("in-process, MCAP", &["--in-process"], "ip_mcap"),
    ("in-process, no MCAP", &["--in-process", "--no-mcap"], "ip"),
    ("multi-process, MCAP zstd", &["--mcap-zstd"], "mp_zstd"),
    ("in-process, MCAP zstd", &["--in-process", "--mcap-zstd"], "ip_zstd"),
];

/// The floors' keys in the figures file, in the order of [`FLOORS`].
const FLOOR_KEYS: [&str; 2] = ["bus", "yield"];

mod common;

use common::record::{Record, command_line};
use common::ring;
use common::{RunFigures, STARTUP_PARTS, median, run_figures};
use supervisor::affinity::{CpuMask, Pinned};

/// The rings of 3 driven per repetition: how their processes wait.
const FLOORS: [&str; 2] = ["bus", "bus, yielding"];

/// Rounds of each ring per repetition.
const RING_ROUNDS: u64 = 20_000;

/// One run of scenario 1.
fn run_once(extra: &[&str], out: &Path) -> RunFigures {
    let mut args = vec!["scenarios/rest_to_rest.toml"];
    args.extend(extra);
    run_figures(&args, out)
}

/// Microseconds per round of a ring of 3 of `kind` on one core. Driven from a thread pinned
/// for the purpose, so that the `ballbot run`s keep the whole mask.
fn ring_of_3(kind: &str) -> f64 {
    std::thread::scope(|s| {
        s.spawn(|| {
            let pinned = Pinned::here();
            ring::drive(kind, 3, RING_ROUNDS, pinned.as_ref().map(|p| CpuMask::single(p.cpu())))
        })
        .join()
        .expect("ring")
    })
}

fn main() {
    if ring::serve_if_relay() {
        return;
    }
    let repetitions = common::repetitions(15);
    let out = std::env::temp_dir().join(format!("ballbot-bench-{}", std::process::id()));
    let (mut times, mut waits) = (vec![Vec::new(); CONFIGS.len()], vec![0; CONFIGS.len()]);
    let mut startups = vec![vec![Vec::new(); 6]; CONFIGS.len()];
    let mut rings = vec![Vec::new(); FLOORS.len()];
    for repetition in 0..repetitions {
        let mut order: Vec<usize> = (0..CONFIGS.len()).collect();
        if repetition % 2 == 1 {
            order.reverse();
        }
        for i in order {
            // SAFETY: sync takes no arguments and cannot fail.
            unsafe { libc::sync() };
            let run = run_once(CONFIGS[i].1, &out);
            times[i].push(run.us_per_step);
            waits[i] += run.log_waits;
            for (all, ms) in startups[i].iter_mut().zip(run.startup_ms) {
                all.push(ms);
            }
        }
        for (i, kind) in FLOORS.iter().enumerate() {
            rings[i].push(ring_of_3(kind));
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let medians: Vec<f64> = times.iter().map(|t| median(t.clone())).collect();
    let mut record = Record::new("lockstep");
    record.figure("runs", repetitions.to_string());
    println!("scenario 1 (rest_to_rest), 25001 steps of 1 ms, {repetitions} runs each, medians:");
    println!("  (waits: times the lockstep found the MCAP writer's queue full, all runs)");
    for (((name, _, key), (m, t)), w) in CONFIGS.iter().zip(medians.iter().zip(&times)).zip(&waits)
    {
        let all: Vec<String> = t.iter().map(|x| format!("{x:.1}")).collect();
        record.figure(format!("{key}_us"), format!("{m:.1}"));
        record.figure(format!("{key}_x"), format!("{:.1}", 1e3 / m));
        record.figure(format!("{key}_waits"), w.to_string());
        println!(
            "  {name:<24} {m:7.1} us/step  {:6.1}x real time  {w:5} waits   [{}]",
            1e3 / m,
            all.join(", ")
        );
    }
    println!("  start-up to the first step (summary.json's startup_s and its parts), medians:");
    for ((name, _, key), parts) in CONFIGS.iter().zip(&startups) {
        let [total, each @ ..] = [0, 1, 2, 3, 4, 5].map(|j| median(parts[j].clone()));
        record.figure(format!("{key}_startup_ms"), format!("{total:.1}"));
        for (part, ms) in STARTUP_PARTS.iter().zip(each) {
            record.figure(format!("{key}_{part}_ms"), format!("{ms:.1}"));
        }
        let each: Vec<String> =
            STARTUP_PARTS.iter().zip(each).map(|(p, ms)| format!("{p} {ms:.1}")).collect();
        println!("  {name:<24} {total:7.1} ms  ({} ms)", each.join(", "));
    }
    // A configuration's cost against another: the median over the repetitions of the ratio of
    // their runs, which ran back to back (robust against the machine's speed moving between
    // repetitions), beside the ratio of their medians.
    let cost = |with: usize, without: usize| {
        let ratios = times[with].iter().zip(&times[without]).map(|(w, wo)| w / wo).collect();
        let percent = |r: f64| (r - 1.0) * 100.0;
        (percent(median(ratios)), percent(medians[with] / medians[without]))
    };
    for (what, key, with_mp, with_ip) in [("MCAP", "mcap", 0, 2), ("MCAP with zstd", "zstd", 4, 5)]
    {
        let ((mp, mp_medians), (ip, ip_medians)) = (cost(with_mp, 1), cost(with_ip, 3));
        record.figure(format!("{key}_mp_pct"), format!("{mp:+.1}"));
        record.figure(format!("{key}_ip_pct"), format!("{ip:+.1}"));
        println!(
            "  {what} costs {mp:+.1} % multi-process, {ip:+.1} % in-process (medians of the \
             run-by-run ratios; of the medians {mp_medians:+.1} % and {ip_medians:+.1} %)"
        );
    }
    println!("  multi-process / in-process (no MCAP): {:.1}x", medians[1] / medians[3]);
    record.figure("mp_over_ip", format!("{:.1}", medians[1] / medians[3]));
    // The multi-process step (no MCAP) against ring of 3 + in-process step (no MCAP), both of
    // the same repetition.
    for ((kind, key), ring) in FLOORS.iter().zip(FLOOR_KEYS).zip(&rings) {
        let floors: Vec<f64> = ring.iter().zip(&times[3]).map(|(r, ip)| r + ip).collect();
        let ratios = times[1].iter().zip(&floors).map(|(mp, f)| mp / f).collect();
        let all: Vec<String> = ring.iter().map(|x| format!("{x:.1}")).collect();
        let (round, ratio) = (median(ring.clone()), median(ratios));
        println!(
            "  ring of 3 ({kind}) {round:.1} us/round [{}]: multi-process step {ratio:.2}x (ring \
             of 3 + in-process step), median of the run-by-run ratios",
            all.join(", "),
        );
        record.figure(format!("ring_{key}_us"), format!("{round:.1}"));
        record.figure(format!("floor_{key}_ratio"), format!("{ratio:.2}"));
    }
    record.write(&command_line("cli", "lockstep"));
}
