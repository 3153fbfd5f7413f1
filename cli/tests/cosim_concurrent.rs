//! Issue 5, "Show": two runs started at the same time on one machine complete with the same
//! results as a run alone (their services are namespaced by run id; they never see each
//! other's samples).

mod cosim_common;

use cosim_common::*;

#[test]
fn two_simultaneous_runs_give_the_results_of_a_run_alone() {
    let _turn = serial();
    let dir = TestDir::new("concurrent");
    let scenario = scenario("rest_to_rest");
    let alone = dir.join("alone");
    run_scenario(&scenario, &alone, &["--duration", "2"]).assert_ok("run alone");
    let outs = [dir.join("a"), dir.join("b")];
    let runs: Vec<Live> = outs
        .iter()
        .map(|out| {
            Live::start(&[
                "run",
                scenario.to_str().unwrap(),
                "--duration",
                "2",
                "--rerun",
                "off",
                "--out",
                out.to_str().unwrap(),
            ])
        })
        .collect();
    let mut ids = Vec::new();
    for mut live in runs {
        ids.push(live.run_id());
        let (status, stderr) = live.finish(std::time::Duration::from_secs(120));
        assert!(status.success(), "{stderr}");
    }
    assert_ne!(ids[0], ids[1], "each run has its own id");
    let reference = Log::read(&alone.join("run.mcap"));
    for out in &outs {
        let log = Log::read(&out.join("run.mcap"));
        assert_same_samples(&reference, &log, "a concurrent run vs the run alone");
        let (s, r) = (summary(out), summary(&alone));
        assert_eq!(s["metrics"], r["metrics"]);
        assert_eq!((s["deadline_misses"].as_u64(), s["faults"].as_u64()), (Some(0), Some(0)));
    }
}
