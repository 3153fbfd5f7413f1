//! Time to plan scenario 1 (N = 500, Algorithm 1 with certificate) and scenario 3 (RRT*,
//! shortcut, joint corridor trajectory and Algorithm 2). Targets: 20 ms and 200 ms. Criterion's
//! medians go to `docs/bench/plan.json` (`scenario1_ms`, `scenario3_ms`).

#[path = "../../cli/benches/common/record.rs"]
mod record;

use criterion::{Criterion, criterion_group};
use planner::PlannerConfig;
use record::{Record, command_line, criterion_median_ns};
use std::hint::black_box;

fn scenario(name: &str) -> PlannerConfig {
    let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    PlannerConfig::from_scenario_toml(&std::fs::read_to_string(path).expect("scenario file"))
        .expect("valid scenario")
}

/// The benchmarks: criterion's name, the scenario file and the figure's name.
const SCENARIOS: [(&str, &str); 2] = [
    ("scenario1_rest_to_rest_n500", "rest_to_rest.toml"),
    ("scenario3_indoor_rrt", "indoor_rrt.toml"),
];

/// The figure of each of [`SCENARIOS`].
const FIGURES: [&str; 2] = ["scenario1_ms", "scenario3_ms"];

fn bench(c: &mut Criterion) {
    let params = model::Params::default();
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    for (name, file) in SCENARIOS {
        let config = scenario(file);
        group.bench_function(name, |b| {
            b.iter(|| planner::plan(black_box(&config), &params, 0.001).expect("plans"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let mut record = Record::new("plan");
    for ((name, _), figure) in SCENARIOS.iter().zip(FIGURES) {
        if let Some(ns) = criterion_median_ns(&format!("plan/{name}")) {
            record.figure(figure, format!("{:.1}", ns / 1e6));
        }
    }
    record.write(&command_line("planner", "plan"));
}
