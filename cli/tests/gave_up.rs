//! Issue 27: a run that gives up says why on the terminal as it happens and in its last words,
//! and still writes `summary.json`, with `outcome` and `reason`.

mod cosim_common;

use cosim_common::*;

/// The built-in controller's step fails at steps 100, 200 and 300 (the node reports it, then
/// exits); one restart fewer than that is allowed.
#[test]
fn a_run_that_gives_up_tells_every_cause_and_writes_an_aborted_summary() {
    let _serial = serial();
    let dir = TestDir::new("gave-up");
    let file = scenario_variant(&dir, "failing.toml", "rest_to_rest", |t| {
        set(t, "timing", "max_restarts", 2);
        t.insert("faults".to_owned(), injected(&[(100, "error"), (200, "error"), (300, "error")]));
    });
    // In process: the same causes, the same summary.
    let inside = dir.join("in");
    let done = run_scenario(&file, &inside, &["--duration", "2", "--in-process"]);
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    let last = "step 300: aborted: the controller failed 3 times, more than timing.max_restarts \
                = 2; the last time: controller 102 failed at step 300: injected fault";
    assert!(done.stderr.contains(last), "{}", done.stderr);
    let summary_in = summary(&inside);
    assert_eq!((&summary_in["outcome"], &summary_in["steps"]), (&"aborted".into(), &300.into()));
    assert!(summary_in["reason"].as_str().unwrap().starts_with("step 300: aborted"));

    let out = dir.join("out");
    let done = run_scenario(&file, &out, &["--duration", "2"]);
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    let told: Vec<&str> = done.stderr.lines().filter(|l| l.starts_with("fault: ")).collect();
    for step in [100, 200, 300] {
        let report = format!("failed at step {step}: injected fault: the controller's step fails");
        assert!(told.iter().any(|l| l.contains(&report)), "step {step} told:\n{}", done.stderr);
    }
    assert!(told.iter().any(|l| l.contains("restart 2 of 2")), "{}", done.stderr);
    let past = "no restart left (timing.max_restarts = 2)";
    assert!(told.iter().any(|l| l.contains(past)), "{}", done.stderr);
    assert!(!done.stderr.contains("restart 3 of 2"), "{}", done.stderr);
    let last = "the controller process failed 3 times, more than timing.max_restarts = 2; the \
                last time: controller 102 failed at step 300: injected fault";
    assert!(done.stderr.contains(last), "{}", done.stderr);

    let summary = summary(&out);
    assert_eq!(summary["outcome"], "aborted", "{summary}");
    let reason = summary["reason"].as_str().unwrap();
    assert!(reason.starts_with("giving up at step 300"), "{reason}");
    assert_eq!(summary["steps"], 300, "the steps run before giving up");
    assert!(out.join("run.mcap").exists());
}

/// A completed run says so.
#[test]
fn a_completed_run_has_outcome_completed() {
    let dir = TestDir::new("completed");
    let out = dir.join("out");
    let done = run_scenario(&scenario("rest_to_rest"), &out, &["--duration", "0.3"]);
    done.assert_ok("a short run");
    let summary = summary(&out);
    assert_eq!(summary["outcome"], "completed", "{summary}");
    assert!(summary.get("reason").is_none(), "{summary}");
}

/// A plant that hangs at step 100 (an injected 3 s delay), and so does its restart: each
/// process gets the same HUNG_DEADLINES (3) missed deadlines before it is killed, the restarted
/// one too, then the run gives up with both faults told.
#[test]
fn a_restarted_plant_gets_its_own_deadlines_before_it_is_called_hung() {
    let _serial = serial();
    let dir = TestDir::new("plant-hangs-twice");
    let file = scenario_variant(&dir, "plant_hangs.toml", "rest_to_rest", |t| {
        set(t, "timing", "max_restarts", 1);
        let mut fault = toml::Table::new();
        for (key, value) in [("role", "plant"), ("kind", "slow")] {
            fault.insert(key.to_owned(), toml::Value::from(value));
        }
        fault.insert("step".to_owned(), toml::Value::Integer(100));
        fault.insert("ms".to_owned(), toml::Value::Float(3000.0));
        t.insert("faults".to_owned(), toml::Value::Array(vec![toml::Value::Table(fault)]));
    });
    let out = dir.join("out");
    let done = run_scenario(&file, &out, &["--duration", "1"]);
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    let log = Log::read(&out.join("run.mcap"));
    let misses = log.events_of(bus::samples::EventKind::DeadlineMiss);
    let plant = misses.iter().filter(|e| e.0 == 100 && e.3.contains("plant output")).count();
    assert_eq!(plant, 6, "3 missed deadlines for each plant process: {misses:?}");
    let hung = log.events_of(bus::samples::EventKind::ComponentFault);
    assert_eq!(hung.len(), 2, "{hung:?}");
    assert!(hung.iter().all(|e| e.3.contains("hung (no output for 3 deadlines)")), "{hung:?}");
}
