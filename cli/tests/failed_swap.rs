//! Issue 27: a swap whose new controller fails to start or to join leaves the old one active.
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
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "the run completes under the old controller:\n{stderr}");
    assert_eq!(summary(&out)["steps"], 6000, "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    assert!(log.events_of(EventKind::Swap).is_empty(), "no switch happened");
    let faults = log.events_of(EventKind::ComponentFault);
    assert_eq!(faults.len(), 3, "one fault per swap that started a process: {faults:?}");
    let commands = log.of("/command");
    assert_eq!(commands.len(), 6000, "every step commanded by the old controller");
}
