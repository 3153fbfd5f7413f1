//! What the supervisor writes: the dense CSV, the SVG plot and the JSON summary.

mod common;

use common::{plan, scenario};
use planner::trajectory::CSV_HEADER;

#[test]
fn csv_has_one_row_per_control_period_and_ends_at_rest_at_the_goal() {
    let config = scenario("rest_to_rest.toml");
    let plan = plan(&config);
    let csv = plan.to_csv();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    assert_eq!(rows.len(), plan.samples());
    assert!(rows.iter().all(|r| r.len() == CSV_HEADER.split(',').count()));
    for (i, r) in rows.iter().enumerate().take(5) {
        assert!((r[0] - i as f64 * plan.control_period_s).abs() < 1e-12);
    }
    let last = rows.last().unwrap();
    assert!(last[0] >= plan.duration_s);
    assert!((last[1] - config.goal[0]).abs() < 1e-7 && (last[2] - config.goal[1]).abs() < 1e-7);
    assert!(last[5..].iter().all(|v| v.abs() < 1e-7), "{last:?}");
}

#[test]
fn svg_shows_map_obstacles_and_trajectory_and_summary_serialises() {
    let config = scenario("obstacle.toml");
    let plan = plan(&config);
    let path = std::env::temp_dir().join(format!("planner-test-{}.svg", std::process::id()));
    planner::plot::write_svg(&plan, &config, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // Map, free region, obstacle and its inflation.
    assert!(svg.matches("<polygon").count() >= 4);
    // Two side candidates and the trajectory.
    assert!(svg.matches("<polyline").count() >= 3);
    let json = serde_json::to_value(plan.summary()).unwrap();
    assert_eq!(json["duration_s"].as_f64(), Some(plan.duration_s));
    assert_eq!(json["samples"].as_u64(), Some(plan.samples() as u64));
    assert!(json["certificate"]["infeasible"]["horizon_s"].as_f64().unwrap() < plan.duration_s);
    assert_eq!(json["candidates"].as_array().unwrap().len(), 2);
}
