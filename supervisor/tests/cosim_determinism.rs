//! Issue 5, "Show": the multi-process run and the in-process run give bit-identical samples
//! on every deterministic channel for every step; two multi-process runs likewise. (`/event`
//! differs by design: the processes announce themselves; `/timing/wall` is wall time.)

mod cosim_common;

use cosim_common::*;

#[test]
fn multi_process_and_in_process_runs_give_bit_identical_samples() {
    let _turn = serial();
    let dir = TestDir::new("determinism");
    let scenario = scenario("rest_to_rest");
    let outs = ["multi-a", "multi-b", "in-process"].map(|n| dir.join(n));
    for (out, extra) in outs.iter().zip([&[][..], &[][..], &["--in-process"][..]]) {
        let mut args = vec!["--duration", "3"];
        args.extend(extra);
        run_scenario(&scenario, out, &args).assert_ok("ballbot run");
    }
    let [a, b, inproc] = outs.each_ref().map(|o| Log::read(&o.join("run.mcap")));
    for log in [&a, &b, &inproc] {
        assert_eq!(log.steps("/truth").len(), 3001);
        assert_eq!(log.steps("/command").len(), 3000);
    }
    assert_same_samples(&a, &inproc, "multi-process vs in-process");
    assert_same_samples(&a, &b, "two multi-process runs");
    assert!(a.of("/timing/wall").len() == 3001 && inproc.of("/timing/wall").is_empty());
    // The summaries agree on everything but wall time.
    let [sa, sb, si] = outs.each_ref().map(|o| summary(o));
    for key in ["steps", "max_tilt_rad", "time_to_goal_s", "metrics", "deadline_misses", "faults"] {
        assert_eq!(sa[key], si[key], "{key}: multi-process vs in-process");
        assert_eq!(sa[key], sb[key], "{key}: two multi-process runs");
    }
}
