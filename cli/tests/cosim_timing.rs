//! Issue 5, "Show": a component made slow (a `slow` fault of the scenario's `[[faults]]`) trips
//! the step deadline
//! (`[timing] step_deadline_ms`), and the scenario's policy acts as configured: `fallback`
//! (the supervisor's controller commands the late steps), `hold` (the last command is applied
//! again), `abort` (the run stops with an error).

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use sim::InstanceId;

const DEADLINE_MS: f64 = 50.0;
const SLOW_FROM: u64 = 1970;
const STEPS: u64 = 2000;

/// Runs 2 s of scenario 1 with `role` sleeping 80 ms per step from step 1970 on (deadline 50 ms).
fn slow_run(dir: &TestDir, policy: &str, role: &str) -> (Finished, std::path::PathBuf) {
    let file = format!("{policy}-{role}.toml");
    let scenario = scenario_variant(dir, &file, "rest_to_rest", |t| {
        set(t, "timing", "step_deadline_ms", DEADLINE_MS);
        set(t, "timing", "policy", policy);
        let mut fault = toml::Table::new();
        fault.insert("role".to_owned(), toml::Value::from(role));
        fault.insert("step".to_owned(), toml::Value::Integer(SLOW_FROM as i64));
        fault.insert("last_step".to_owned(), toml::Value::Integer(STEPS as i64));
        fault.insert("kind".to_owned(), toml::Value::from("slow"));
        fault.insert("ms".to_owned(), toml::Value::from(80.0));
        t.insert("faults".to_owned(), toml::Value::Array(vec![toml::Value::Table(fault)]));
    });
    let out = dir.join(&format!("{policy}-{role}"));
    (run_scenario(&scenario, &out, &["--duration", "2"]), out)
}

/// The steps of an event kind.
fn steps_of(log: &Log, kind: EventKind) -> Vec<u64> {
    log.events_of(kind).iter().map(|e| e.0).collect()
}

#[test]
fn fallback_policy_commands_every_late_step() {
    let _turn = serial();
    let dir = TestDir::new("slow-fallback");
    let (finished, out) = slow_run(&dir, "fallback", "controller");
    finished.assert_ok("run with a slow controller");
    let late: Vec<u64> = (SLOW_FROM..STEPS).collect();
    let s = summary(&out);
    assert_eq!(s["deadline_misses"], late.len(), "every slow step misses its deadline");
    assert_eq!(s["faults"], late.len(), "one fallback per late step");
    assert!(s["max_tilt_rad"].as_f64().unwrap() < 0.1);
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(steps_of(&log, EventKind::DeadlineMiss), late);
    assert_eq!(steps_of(&log, EventKind::Fallback), late);
    for e in log.events_of(EventKind::DeadlineMiss) {
        assert_eq!(e.2, 100, "the controller is blamed");
        assert!(e.3.starts_with(&format!("no command for step {}", e.0)), "{e:?}");
    }
    assert!(log.events_of(EventKind::ComponentFault).is_empty(), "late is not hung");
    assert_eq!(
        log.steps("/command"),
        (0..SLOW_FROM).collect::<Vec<_>>(),
        "late commands are not taken"
    );
    for t in &log.of("/tick")[SLOW_FROM as usize + 1..] {
        assert_eq!(t.u64("source").unwrap(), InstanceId::SUPERVISOR.0, "the fallback's torques");
    }
}

#[test]
fn fallback_policy_covers_a_slow_estimator_with_the_standby_estimate() {
    let _turn = serial();
    let dir = TestDir::new("slow-estimator");
    let (finished, out) = slow_run(&dir, "fallback", "estimator");
    finished.assert_ok("run with a slow estimator");
    let late: Vec<u64> = (SLOW_FROM..STEPS).collect();
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(steps_of(&log, EventKind::Fallback), late);
    assert!(log.events_of(EventKind::DeadlineMiss).iter().all(|e| e.2 == InstanceId::ESTIMATOR.0));
    // Every step still has one estimate: the late ones are the supervisor's standby estimator's.
    assert_eq!(log.steps("/estimate"), (0..=STEPS).collect::<Vec<_>>());
    for e in log.of("/estimate") {
        let k = e.step().unwrap();
        let sender = if k >= SLOW_FROM { InstanceId::SUPERVISOR } else { InstanceId::ESTIMATOR }.0;
        assert_eq!(e.u64("sender").unwrap(), sender, "estimate {k}");
    }
}

#[test]
fn hold_policy_applies_the_last_command_again() {
    let _turn = serial();
    let dir = TestDir::new("slow-hold");
    let (finished, out) = slow_run(&dir, "hold", "controller");
    finished.assert_ok("run with a slow controller");
    assert_eq!(summary(&out)["deadline_misses"], STEPS - SLOW_FROM);
    let log = Log::read(&out.join("run.mcap"));
    let held = log.events_of(EventKind::Fallback);
    assert_eq!(held.len() as u64, STEPS - SLOW_FROM);
    assert!(held.iter().all(|e| e.3 == "the last command is held this step"), "{held:?}");
    // Tick k carries the torques approved for step k - 1: from tick 1970 on, always those of
    // command 1969.
    let last = log.of("/command").last().unwrap();
    assert_eq!(last.step().unwrap(), SLOW_FROM - 1);
    let tau = last.f64s::<3>("tau_v").unwrap();
    for t in &log.of("/tick")[SLOW_FROM as usize..] {
        assert_eq!(t.f64s::<3>("tau_v").unwrap(), tau, "step {}", t.step().unwrap());
    }
}

#[test]
fn abort_policy_stops_the_run_with_a_clear_error() {
    let _turn = serial();
    let dir = TestDir::new("slow-abort");
    let (finished, out) = slow_run(&dir, "abort", "controller");
    assert_eq!(finished.status.code(), Some(2), "{}", finished.stderr);
    assert!(
        finished.stderr.contains(&format!(
            "step {SLOW_FROM}: aborted by the miss policy: no command before the deadline"
        )),
        "{}",
        finished.stderr
    );
    // Issue 27: an aborted run's summary says so, and why.
    let summary = summary(&out);
    assert_eq!(summary["outcome"], "aborted", "{summary}");
    let reason = summary["reason"].as_str().unwrap();
    assert!(reason.contains("aborted by the miss policy"), "{reason}");
    // The log is complete up to the aborted step.
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(log.warning, None);
    assert_eq!(log.steps("/tick"), (0..=SLOW_FROM).collect::<Vec<_>>());
    assert_eq!(steps_of(&log, EventKind::DeadlineMiss), vec![SLOW_FROM]);
}
