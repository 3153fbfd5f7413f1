//! The tracked robot keeps its footprint clear of the obstacles: the planner's tracking tube
//! (`[planner] tracking_margin`, 0.06 m by default) against the tracking error of every
//! built-in law, over a seeded sweep of scenario 3 with sensor noise and varied robots, and
//! without the tube the robot clips them.

mod cosim_common;

use cosim_common::*;

/// `ballbot sweep` of `scenario` with 50 seeds, noise and no push into `out`; the smallest
/// `min_clearance_m` per controller and its run count.
fn least_clearances(scenario: &std::path::Path, out: &std::path::Path) -> Vec<(String, f64, u64)> {
    let scenario = scenario.to_str().unwrap();
    let out_arg = out.to_str().unwrap();
    let args = ["sweep", scenario, "--seeds", "50", "--noise", "--max-push", "0", "--out", out_arg];
    run(&args).assert_ok("the sweep");
    let text = std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("json");
    json["distributions"]
        .as_array()
        .expect("distributions")
        .iter()
        .map(|d| {
            let clearance = d["metrics"]
                .as_array()
                .unwrap()
                .iter()
                .find(|m| m["metric"] == "min_clearance_m")
                .expect("min_clearance_m among the sweep's metrics");
            let q = clearance;
            let name = d["controller"].as_str().unwrap().to_owned();
            (name, q["min"].as_f64().unwrap(), q["n"].as_u64().unwrap())
        })
        .collect()
}

#[test]
fn fifty_noisy_runs_of_every_law_keep_the_footprint_clear_with_the_tube_and_not_without() {
    let _turn = serial();
    let dir = TestDir::new("clearance");
    let with_tube = least_clearances(&scenario("indoor_rrt_cone"), &dir.join("tube"));
    let no_tube = scenario_variant(&dir, "no_tube.toml", "indoor_rrt_cone", |t| {
        set(t, "planner", "tracking_margin", 0.0);
    });
    let without = least_clearances(&no_tube, &dir.join("no-tube"));
    for ((law, least, n), (_, bare, _)) in with_tube.iter().zip(&without) {
        println!("{law}: least clearance {least:.4} m with the tube, {bare:.4} m without");
        assert_eq!(*n, 50, "{law}: every run reports its clearance");
        assert!(*least >= 0.0, "{law}: the robot touched an obstacle ({least} m)");
    }
    assert!(
        without.iter().any(|(_, bare, _)| *bare < 0.0),
        "without the tube some law clips an obstacle: {without:?}"
    );
}
