//! One step sequence: the same injected faults (a controller step that fails, one that takes
//! longer than the step deadline, one that commands NaN) under the `fallback` and the `hold`
//! policy give the same run in process and across processes: every channel but the wall-clock
//! ones, `/event` included, bit for bit, and the same fault counts.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;

/// `(step, kind, subject, text)` of the events of `kind`.
fn of(log: &Log, kind: EventKind) -> Vec<(u64, u64, String)> {
    log.events_of(kind)
        .into_iter()
        .filter(|e| !e.3.contains(" ms"))
        .map(|e| (e.0, e.2, e.3))
        .collect()
}

#[test]
fn the_same_faults_give_the_same_run_in_process_and_across_processes() {
    let _turn = serial();
    let dir = TestDir::new("same-faults");
    for policy in ["fallback", "hold"] {
        let scenario = scenario_variant(&dir, &format!("{policy}.toml"), "rest_to_rest", |t| {
            t.insert("faults".to_owned(), injected(&[(300, "error"), (500, "slow"), (700, "nan")]));
            set(t, "timing", "policy", policy);
            set(t, "timing", "step_deadline_ms", 100.0);
        });
        let runs = ["multi", "in-process"].map(|n| dir.join(&format!("{policy}-{n}")));
        run_scenario(&scenario, &runs[0], &["--duration", "1"]).assert_ok("multi-process run");
        run_scenario(&scenario, &runs[1], &["--duration", "1", "--in-process"])
            .assert_ok("in-process run");
        let [multi, inproc] = runs.each_ref().map(|o| Log::read(&o.join("run.mcap")));
        assert_same_samples(&multi, &inproc, &format!("policy {policy}"));
        let [sm, si] = runs.each_ref().map(|o| summary(o));
        for key in ["steps", "deadline_misses", "faults", "max_tilt_rad", "metrics"] {
            assert_eq!(sm[key], si[key], "policy {policy}: summary {key}");
        }

        // What the events say, in both (they are the same).
        let held = if policy == "hold" { "the last command is held" } else { "fallback commands" };
        let fallbacks = of(&multi, EventKind::Fallback);
        assert_eq!(fallbacks.iter().map(|e| e.0).collect::<Vec<_>>(), [300, 500, 700]);
        assert!(fallbacks.iter().all(|e| e.2.starts_with(held)), "{policy}: {fallbacks:?}");
        let misses = of(&multi, EventKind::DeadlineMiss);
        assert_eq!(
            misses,
            [
                (300, 100, "no command for step 300 (from the controller)".to_owned()),
                (500, 101, "no command for step 500 (from the controller)".to_owned()),
            ]
        );
        let faults = of(&multi, EventKind::ComponentFault);
        assert_eq!(faults.len(), 2, "the controller's report and the restart: {faults:?}");
        assert!(faults[0].2.starts_with("controller 100 failed at step 300: injected fault"));
        assert_eq!(
            faults[1].2,
            "controller 100 failed (its step returned an error) at step 300; restart 1 of 3"
        );
        let swaps = of(&multi, EventKind::Swap);
        assert_eq!(
            swaps,
            [(
                301,
                101,
                "controller 100 -> 101, replacing a failed instance (hsmc-eso)".to_owned()
            )]
        );
        let refused = of(&multi, EventKind::CommandRefused);
        assert_eq!(refused, [(700, 101, "non-finite torque".to_owned())]);
        assert_eq!(sm["deadline_misses"], 2);
        assert_eq!(sm["faults"], 4, "three refused or missing commands and one restart");
    }
}

/// A fault only processes can have is refused in process, before anything runs; a fault that
/// makes no sense is refused with its index.
#[test]
fn faults_the_in_process_runner_cannot_have_are_refused_with_a_reason() {
    let dir = TestDir::new("process-faults");
    let slow_estimator = scenario_variant(&dir, "estimator.toml", "rest_to_rest", |t| {
        let mut fault = toml::Table::new();
        fault.insert("role".to_owned(), toml::Value::from("estimator"));
        fault.insert("step".to_owned(), toml::Value::Integer(10));
        fault.insert("kind".to_owned(), toml::Value::from("slow"));
        fault.insert("ms".to_owned(), toml::Value::from(5.0));
        t.insert("faults".to_owned(), toml::Value::Array(vec![toml::Value::Table(fault)]));
    });
    let refused = run_scenario(&slow_estimator, &dir.join("in"), &["--in-process"]);
    assert_eq!(refused.status.code(), Some(2), "{}", refused.stderr);
    assert!(refused.stderr.contains("run it without --in-process"), "{}", refused.stderr);

    let no_ms = scenario_variant(&dir, "no-ms.toml", "rest_to_rest", |t| {
        t.insert("faults".to_owned(), injected(&[(10, "error"), (20, "nan")]));
        let faults = t["faults"].as_array_mut().unwrap();
        faults[1].as_table_mut().unwrap().insert("kind".to_owned(), toml::Value::from("slow"));
    });
    let refused = run_scenario(&no_ms, &dir.join("no-ms"), &["--in-process"]);
    assert_eq!(refused.status.code(), Some(2), "{}", refused.stderr);
    assert!(refused.stderr.contains("faults[1].ms = 0 must be > 0"), "{}", refused.stderr);
}
