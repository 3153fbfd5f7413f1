//! Issue 27: a swap whose new controller fails to start, to join or to take over leaves the old
//! one active.
//! `ballbot swap` exits non-zero naming the cause, the run completes under the old controller,
//! and the failures are not charged to the active controller's restart budget.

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
    let undone = "taking over; controller 100 is active again";
    assert!(swap.stderr.contains(undone), "{}", swap.stderr);
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "the run completes under the old controller:\n{stderr}");
    assert_eq!(summary(&out)["steps"], 6000, "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(swaps.len(), 2, "to the failing controller and back: {swaps:?}");
    assert_eq!((swaps[0].2, swaps[1].2), (105, 100), "{swaps:?}");
    assert_eq!(swaps[1].0, swaps[0].0, "back at the step it failed: {swaps:?}");
    let faults = log.events_of(EventKind::ComponentFault);
    // One per swap that started a process, and the failing one's own report.
    assert_eq!(faults.len(), 5, "{faults:?}");
    let commands = log.of("/command");
    assert_eq!(commands.len(), 5999, "every step but the failed one commanded by controller 100");
}
