//! The multi-process run and the in-process run give the same
//! messages, bit for bit, on every channel but the wall-clock ones (`/timing/wall`,
//! `/timing/planner/wall`, `/event/wall`, `/join/wall`, `/admission/wall`), `/event` included,
//! for every step; two multi-process runs likewise. The scenario swaps controllers half-way, so
//! that `/event` has something to agree on.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;

#[test]
fn multi_process_and_in_process_runs_give_bit_identical_samples() {
    let _turn = serial();
    let dir = TestDir::new("determinism");
    let scenario = scenario_variant(&dir, "swap.toml", "rest_to_rest", |t| {
        let swap = toml::Table::from_iter([
            ("at".to_owned(), toml::Value::from(1.5)),
            ("controller".to_owned(), toml::Value::from("pd-eso")),
        ]);
        t.insert("events".to_owned(), toml::Value::Array(vec![toml::Value::Table(swap)]));
    });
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
    let swaps = a.events_of(EventKind::Swap);
    assert_eq!(swaps.len(), 1, "{:?}", a.events());
    assert_eq!(a.of("/event").len(), 1, "only the swap is a deterministic event");
    assert!(
        !a.of("/event/wall").is_empty() && !a.of("/join/wall").is_empty(),
        "the processes' start-up and join are logged, on wall-clock channels"
    );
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
