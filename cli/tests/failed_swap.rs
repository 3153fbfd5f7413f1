//! Issue 27: a swap whose new controller fails to start, to join or to take over leaves the old
//! one active.
//! `ballbot swap` exits non-zero naming the cause (a Python controller's exception), the run
//! completes under the old controller, and the failures are not charged to the active
//! controller's restart budget.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use std::time::Duration;

#[test]
fn a_swap_to_a_controller_that_cannot_start_keeps_the_old_one() {
    let _serial = serial();
    assert!(have("python3", &["--version"]), "this test needs python3");
    let dir = TestDir::new("failed-swap");
    // One restart allowed: four failed swaps would exceed it, were they charged to it.
    let file = scenario_variant(&dir, "one-restart.toml", "rest_to_rest", |t| {
        set(t, "timing", "max_restarts", 1)
    });
    let out = dir.join("out");
    let run_id = format!("failed-swap-{}", std::process::id());
    let extra = ["--duration", "6", "--realtime", "2", "--run-id", &run_id];
    let mut live = Live::run(&file, &out, &extra);
    live.wait_for("all components ready", Duration::from_secs(60));
    let cases = [
        ("no-such-python3 my_controller.py", "refused: starting the controller `no-such-python3"),
        ("python3 no_such_controller.py", "exited with code 2 before it took over"),
        ("python3 -c \"raise RuntimeError('boom')\"", "exited with code 1 before it took over"),
        ("python3 -c \"import no_such_module\"", "exited with code 1 before it took over"),
    ];
    for (exec, cause) in cases {
        let swap = run(&["swap", &run_id, "--exec", exec]);
        assert_eq!(swap.status.code(), Some(2), "{exec}: {}\n{}", swap.stdout, swap.stderr);
        assert!(swap.stderr.contains(cause), "{exec}: {cause}:\n{}", swap.stderr);
        if cause.contains("took over") {
            assert!(swap.stderr.contains("controller 100 stays active"), "{}", swap.stderr);
        }
    }
    // A built-in controller whose every step fails (its own scenario injects the fault) joins,
    // is switched to, fails its first step: the old one commands again.
    let failing = scenario_variant(&dir, "failing.toml", "rest_to_rest", |t| {
        let mut fault = toml::Table::new();
        fault.insert("step".to_owned(), toml::Value::Integer(0));
        fault.insert("last_step".to_owned(), toml::Value::Integer(100_000));
        fault.insert("kind".to_owned(), toml::Value::from("error"));
        t.insert("faults".to_owned(), toml::Value::Array(vec![toml::Value::Table(fault)]));
    });
    let node = format!(
        "sh -c 'exec {} node controller --law pd-eso --run-id {run_id} --scenario {} \
         --instance \"$BALLBOT_INSTANCE\"'",
        env!("CARGO_BIN_EXE_ballbot"),
        failing.display()
    );
    let swap = run(&["swap", &run_id, "--exec", &node]);
    assert_eq!(swap.status.code(), Some(2), "{}\n{}", swap.stdout, swap.stderr);
    let undone = "controller 100 is active again; controller 105 failed at step";
    assert!(swap.stderr.contains(undone), "{}", swap.stderr);
    assert!(swap.stderr.contains("injected fault"), "{}", swap.stderr);
    // A Python controller whose first step raises: the same, and `swap` quotes the exception.
    let raises = "python3 cli/tests/python/hostile.py raises now";
    let swap = run(&["swap", &run_id, "--exec", raises]);
    assert_eq!(swap.status.code(), Some(2), "{}\n{}", swap.stdout, swap.stderr);
    let undone = "controller 100 is active again; controller 106 failed at step";
    assert!(swap.stderr.contains(undone), "{}", swap.stderr);
    assert!(swap.stderr.contains("RuntimeError: boom"), "{}", swap.stderr);
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "the run completes under the old controller:\n{stderr}");
    assert_eq!(summary(&out)["steps"], 6000, "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(swaps.len(), 4, "to each failing controller and back: {swaps:?}");
    let to: Vec<u64> = swaps.iter().map(|s| s.2).collect();
    assert_eq!(to, [105, 100, 106, 100], "{swaps:?}");
    assert_eq!(swaps[1].0, swaps[0].0, "back at the step it failed: {swaps:?}");
    assert_eq!(swaps[3].0, swaps[2].0, "back at the step it failed: {swaps:?}");
    let faults = log.events_of(EventKind::ComponentFault);
    // One per swap that started a process, and the failing ones' own reports.
    assert_eq!(faults.len(), 7, "{faults:?}");
    let commands = log.of("/command");
    assert_eq!(commands.len(), 5998, "every step but the failed ones commanded by controller 100");
}
