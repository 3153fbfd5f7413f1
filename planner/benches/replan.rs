//! The online replanner's cost (issue 32): every cycle of `scenarios/indoor_movers.toml` with
//! `replan = true` (40 s of simulated time at 10 Hz, one convex program per cycle), run
//! `REPEATS` times (first argument, default 5). Prints and records in `docs/bench/replan.json`
//! the cycles' solve time (`p50_ms`, `p99_ms`, `max_ms`, over every cycle of every repetition;
//! the target is p99 <= 20 ms on one core) and the replanned reference's real-time factor
//! (`realtime_x`: simulated seconds per second of solving, the median repetition).

#[path = "../../cli/benches/common/record.rs"]
mod record;

use planner::PlannerConfig;
use planner::replan::Replanner;
use record::{Record, command_line};
use std::time::{Duration, Instant};

/// The control period the scenario runs at \[s\].
const PERIOD: f64 = 0.001;

/// Simulated time replanned per repetition \[s\].
const HORIZON_S: f64 = 40.0;

fn scenario() -> PlannerConfig {
    let path = format!("{}/../scenarios/indoor_movers.toml", env!("CARGO_MANIFEST_DIR"));
    let mut config =
        PlannerConfig::from_scenario_toml(&std::fs::read_to_string(path).expect("scenario file"))
            .expect("valid scenario");
    config.replan = true;
    config
}

/// The `q` quantile of the sorted `times` in milliseconds.
fn quantile_ms(times: &[Duration], q: f64) -> f64 {
    let i = ((times.len() - 1) as f64 * q).round() as usize;
    times[i].as_secs_f64() * 1e3
}

fn main() {
    let repeats: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(5).max(1);
    let config = scenario();
    let route = planner::plan(&config, &model::Params::default(), PERIOD).expect("plans");
    let mut cycles = Vec::new();
    let mut factors = Vec::new();
    for _ in 0..repeats {
        let mut replanner = Replanner::new(&config, &route.trajectory, PERIOD).expect("10 Hz");
        let started = Instant::now();
        let count = (HORIZON_S * config.replan_rate_hz).round() as usize;
        for _ in 0..count {
            replanner.cycle();
            cycles.push(replanner.last_solve());
        }
        factors.push(HORIZON_S / started.elapsed().as_secs_f64());
    }
    cycles.sort();
    factors.sort_by(f64::total_cmp);
    let (p50, p99, max) =
        (quantile_ms(&cycles, 0.5), quantile_ms(&cycles, 0.99), quantile_ms(&cycles, 1.0));
    let realtime = factors[factors.len() / 2];
    println!(
        "replanning indoor_movers.toml, {} cycles in {repeats} repetitions: solve p50 {p50:.2} ms, \
         p99 {p99:.2} ms, max {max:.2} ms; the replanned reference at {realtime:.1}x real time",
        cycles.len()
    );
    let mut record = Record::new("replan");
    record.figure("p50_ms", format!("{p50:.2}"));
    record.figure("p99_ms", format!("{p99:.2}"));
    record.figure("max_ms", format!("{max:.2}"));
    record.figure("realtime_x", format!("{realtime:.1}"));
    record.figure("cycles", cycles.len().to_string());
    record.write(&command_line("planner", "replan"));
}
