//! The published results regenerate themselves: the README's generated section, the figures
//! marked in its prose and `docs/results.md` are exactly what `ballbot results` writes from the
//! code as it is, so a change that moves a number (a gain, the planner, a law) fails here,
//! naming the line. The figures behind claims are asserted too: the tracking tube
//! (`[planner] tracking_margin`) keeps every run of the seeded, noisy sweep of scenario 3 clear
//! of the obstacles, and without it some law clips one; and the pushes towards the nearest
//! obstacle show what the in-loop barrier holds and where braking within the tilt bound ends.

mod cosim_common;

use cosim_common::*;

#[test]
fn the_published_results_are_what_the_code_produces() {
    let dir = TestDir::new("results");
    let figures = dir.join("figures.json");
    let checked = run(&["results", "--check", "--figures", figures.to_str().unwrap()]);
    assert!(
        checked.status.success(),
        "the README or docs/results.md no longer match the code; regenerate with \
         `cargo run --release -- results` and review the diff:\n{}",
        checked.stderr
    );
    let text = std::fs::read_to_string(&figures).expect("the figures");
    let figures: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    let count = |name: &str| -> u64 {
        figures[name].as_str().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name}"))
    };
    assert_eq!(count("tube_runs"), 3 * count("clearance_seeds"), "every law ran every seed");
    assert_eq!(count("tube_clear"), count("tube_runs"), "with the tube every run is clear");
    assert!(count("bare_clipping") > 0, "without the tube some law clips an obstacle");
    // The pushes towards the nearest obstacle (README, "Obstacles in the loop"): the barrier
    // holds 10 N and keeps more than without it; 40 N leaves the robot faster than braking
    // within the tilt bound can stop in the clearance left, and the filter says it gave.
    let metres = |name: &str| -> f64 {
        figures[name].as_str().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name}"))
    };
    assert!(metres("push10_with") >= 0.0, "10 N: the footprint stays clear");
    assert!(metres("push10_with") > metres("push10_without") + 0.01, "10 N: the barrier helps");
    assert!(metres("braking_distance") > metres("push40_gap"), "40 N cannot be braked in time");
    assert!(metres("push40_with") < 0.0 && count("push40_relaxed") > 0, "40 N: it gives, flagged");
}
