//! Start-up time: `summary.json` reports `startup_s`, the time from `ballbot run` to the first
//! step, and its parts (launch, planning, outputs, spawn, joins), for runs as separate
//! processes and in one process.

mod cosim_common;

use cosim_common::*;

/// The parts `summary.json` gives the start-up, in order.
const PARTS: [&str; 5] = ["launch_s", "planning_s", "outputs_s", "spawn_s", "joins_s"];

/// Runs scenario 1 for 2 s with `extra`; the start-up keys of its `summary.json`, checked to be
/// present, positive, the sum of their parts, and less than the command's wall time and
/// the lockstep's own; returns the parts.
fn startup_of(
    dir: &TestDir,
    name: &str,
    extra: &[&str],
) -> serde_json::Map<String, serde_json::Value> {
    let out = dir.join(name);
    let mut args = vec!["--duration", "2"];
    args.extend(extra);
    let run = run_scenario(&scenario("rest_to_rest"), &out, &args);
    run.assert_ok(name);
    let s = summary(&out);
    let total = s["startup_s"].as_f64().expect("startup_s in summary.json");
    let parts = s["startup"].as_object().expect("startup's parts in summary.json").clone();
    let sum: f64 = PARTS.iter().map(|p| parts[*p].as_f64().expect(p)).sum();
    println!("{name}: startup_s {total:.4} s, {parts:?}, command {:?}", run.wall);
    assert!(total > 0.0 && (sum - total).abs() < 1e-9, "{name}: {total} against parts {sum}");
    assert!(PARTS.iter().all(|p| parts[*p].as_f64().unwrap() >= 0.0), "{name}: {parts:?}");
    assert!(parts["planning_s"].as_f64().unwrap() > 0.0, "{name}: planning takes time");
    let wall = s["wall_time_s"].as_f64().unwrap();
    assert!(total + wall < run.wall.as_secs_f64(), "{name}: start-up {total} + steps {wall} s");
    parts
}

#[test]
fn summary_json_reports_the_start_up_and_its_parts_in_both_modes() {
    let _turn = serial();
    let dir = TestDir::new("startup");
    let multi = startup_of(&dir, "multi", &[]);
    for part in ["spawn_s", "joins_s"] {
        assert!(multi[part].as_f64().unwrap() > 0.0, "processes take time to {part}: {multi:?}");
    }
    let single = startup_of(&dir, "in-process", &["--in-process"]);
    assert!(single["spawn_s"].as_f64().unwrap() > 0.0, "building the components: {single:?}");
    assert_eq!(single["joins_s"].as_f64(), Some(0.0), "nothing joins in process: {single:?}");
}

/// The planner process takes the supervisor's plan from stdin instead of planning again
/// (`sim::plan_handover`), and refuses one planned from another scenario's inputs, saying so,
/// before it joins any run.
#[test]
fn a_planner_process_refuses_a_plan_handed_over_from_another_scenario() {
    let planned = sim::Scenario::load(&scenario("rest_to_rest")).expect("scenario 1");
    let source = sim::reference::ReferenceSource::plan(&planned).expect("plan");
    let bytes = sim::plan_handover::encode(&source, &planned).expect("a planned reference");
    let mut planner = ballbot();
    planner.args(["node", "planner", "--run-id", "handover-refused", "--plan-on-stdin"]);
    planner.args(["--instance", &sim::InstanceId::PLANNER.to_string(), "--scenario"]);
    let mut child = planner
        .arg(scenario("obstacle"))
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("ballbot node planner");
    std::io::Write::write_all(&mut child.stdin.take().expect("stdin"), &bytes).expect("write");
    let done = child.wait_with_output().expect("planner exits");
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(!done.status.success(), "a stale plan is refused: {stderr}");
    assert!(stderr.contains("planned from other inputs than this scenario's"), "{stderr}");
}
