//! Time to plan scenario 1 (N = 500, Algorithm 1 with certificate) and scenario 3 (RRT*,
//! shortcut, joint corridor trajectory and Algorithm 2). Targets: 20 ms and 200 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use planner::PlannerConfig;
use std::hint::black_box;

fn scenario(name: &str) -> PlannerConfig {
    let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    PlannerConfig::from_scenario_toml(&std::fs::read_to_string(path).expect("scenario file"))
        .expect("valid scenario")
}

fn bench(c: &mut Criterion) {
    let params = model::Params::default();
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    for (name, file) in [
        ("scenario1_rest_to_rest_n500", "rest_to_rest.toml"),
        ("scenario3_indoor_rrt", "indoor_rrt.toml"),
    ] {
        let config = scenario(file);
        group.bench_function(name, |b| {
            b.iter(|| planner::plan(black_box(&config), &params, 0.001).expect("plans"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
