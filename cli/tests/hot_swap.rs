//! Issue 6, "Show": a scripted swap HSMC-ESO -> PD-ESO -> HSMC-ESO during scenario 1 and
//! swaps requested from a second process during a live run: every step has exactly one
//! command, from the instance its tick names as active; the tilt stays under 0.1 rad (scripted)
//! and under what the worse law alone gives (requested, at wall-clock steps); the log shows
//! every switch. The scripted run is also bit-identical to the in-process run.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use std::time::Duration;

/// Every step before the last has exactly one command, from the instance that tick `k` names
/// as active; returns the `(step, instance)` at which the active instance changes.
fn switches(log: &Log, steps: u64) -> Vec<(u64, u64)> {
    let ticks = log.of("/tick");
    let commands = log.of("/command");
    assert_eq!(log.steps("/command"), (0..steps).collect::<Vec<_>>(), "one command per step");
    assert!(log.events_of(EventKind::Fallback).is_empty(), "no step needs the fallback");
    let mut changes = Vec::new();
    let mut active = ticks[0].u64("active_controller").unwrap();
    for (t, c) in ticks.iter().zip(commands) {
        let k = t.step().unwrap();
        let now = t.u64("active_controller").unwrap();
        assert_eq!(c.u64("sender").unwrap(), now, "step {k}: the command is the active instance's");
        if now != active {
            changes.push((k, now));
            active = now;
        }
    }
    changes
}

#[test]
fn scripted_swaps_switch_at_their_step_with_one_command_per_step() {
    let _turn = serial();
    let dir = TestDir::new("scripted-swap");
    let scenario = scenario_variant(&dir, "swaps.toml", "rest_to_rest", |t| {
        let swap = |at: f64, law: &str| {
            let mut e = toml::Table::new();
            e.insert("at".into(), at.into());
            e.insert("controller".into(), law.into());
            toml::Value::Table(e)
        };
        // PD-ESO has no tilt safety filter: on its own it tilts to 0.16 rad in scenario 1's
        // acceleration; it is swapped in for the cruise.
        t.insert(
            "events".into(),
            toml::Value::Array(vec![swap(5.0, "pd-eso"), swap(10.0, "hsmc-eso")]),
        );
    });
    let (multi, inproc) = (dir.join("multi"), dir.join("in-process"));
    run_scenario(&scenario, &multi, &["--duration", "13"]).assert_ok("multi-process run");
    run_scenario(&scenario, &inproc, &["--duration", "13", "--in-process"])
        .assert_ok("in-process run");
    let log = Log::read(&multi.join("run.mcap"));
    assert_eq!(switches(&log, 13000), vec![(5000, 101), (10000, 102)]);
    let swaps = log.events_of(EventKind::Swap);
    let seen: Vec<(u64, u64, &str)> = swaps.iter().map(|e| (e.0, e.2, e.3.as_str())).collect();
    assert_eq!(
        seen,
        vec![
            (5000, 101, "controller 100 -> 101 (pd-eso)"),
            (10000, 102, "controller 101 -> 102 (hsmc-eso)")
        ]
    );
    let tilt = max_tilt(&log);
    assert!(tilt < 0.1, "max tilt {tilt}");
    // The same swaps in one process: the same samples, bit for bit.
    let inproc = Log::read(&inproc.join("run.mcap"));
    assert_same_samples(&log, &inproc, "scripted swaps, multi-process vs in-process");
    let swaps_in: Vec<(u64, u64)> =
        inproc.events_of(EventKind::Swap).iter().map(|e| (e.0, e.2)).collect();
    assert_eq!(swaps_in, vec![(5000, 101), (10000, 102)]);
}

#[test]
fn swaps_requested_from_a_second_process_during_a_live_run() {
    let _turn = serial();
    let dir = TestDir::new("requested-swap");
    // Each new controller takes 50 ms (100 steps) to start after joining the bus: no sample it
    // needs may be lost meanwhile.
    let scenario = scenario_variant(&dir, "slow-start.toml", "rest_to_rest", |t| {
        let mut fault = toml::Table::new();
        fault.insert("step".to_owned(), toml::Value::Integer(0));
        fault.insert("kind".to_owned(), toml::Value::from("slow-start"));
        fault.insert("ms".to_owned(), toml::Value::from(50.0));
        t.insert("faults".to_owned(), toml::Value::Array(vec![toml::Value::Table(fault)]));
    });
    let out = dir.join("out");
    let run_id = format!("swap-test-{}", std::process::id());
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "8",
        "--realtime",
        "2",
        "--rerun",
        "off",
        "--out",
        out.to_str().unwrap(),
        "--run-id",
        &run_id,
    ]);
    assert_eq!(live.run_id(), run_id, "the supervisor prints its run id");
    live.wait_for("all components ready", Duration::from_secs(60));
    let laws = ["pd-eso", "hsmc-eso", "pd-eso", "hsmc-eso", "pd-eso"];
    let mut latencies = Vec::new();
    for law in laws {
        std::thread::sleep(Duration::from_millis(150));
        let swap = run(&["swap", &run_id, "--controller", law]);
        swap.assert_ok(&format!("ballbot swap --controller {law}"));
        // "controller 100 -> 101, requested at step 400: 57 steps, 28.3 ms later (pd-eso)"
        let text = swap.stdout.trim().to_owned();
        let after = text.split("requested at step ").nth(1).unwrap_or_else(|| panic!("{text}"));
        let steps: u64 =
            after.split(": ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        let ms: f64 = after.split(", ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        latencies.push((steps, ms));
    }
    let refused = run(&["swap", &run_id, "--controller", "bang-bang"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(refused.stderr.contains("unknown controller law"), "{}", refused.stderr);
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "{stderr}");
    let gone = run(&["swap", &run_id, "--controller", "pd-eso"]);
    assert_eq!(gone.status.code(), Some(2), "no live run");
    assert!(gone.stderr.contains("no live run"), "{}", gone.stderr);

    let log = Log::read(&out.join("run.mcap"));
    let changes = switches(&log, 8000);
    assert_eq!(changes.iter().map(|c| c.1).collect::<Vec<_>>(), vec![101, 102, 103, 104, 105]);
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(
        swaps.iter().map(|e| (e.0, e.2)).collect::<Vec<_>>(),
        changes,
        "a Swap event per switch"
    );
    // The swaps land at steps the wall clock picks, so the tilt depends on which law has the
    // robot at the peak of the motion: no swap may tilt it more than the worse of the two laws
    // does on its own over the same run.
    let tilt = max_tilt(&log);
    let alone = |law: &str| {
        let out = dir.join(law);
        // The same robot and motion (the slow start is a fault of processes only).
        let same = cosim_common::scenario("rest_to_rest");
        run_scenario(&same, &out, &["--in-process", "--duration", "8", "--controller", law])
            .assert_ok(law);
        max_tilt(&Log::read(&out.join("run.mcap")))
    };
    let worst = alone("pd-eso").max(alone("hsmc-eso"));
    eprintln!("max tilt {tilt:.4} rad with swaps at {changes:?}, {worst:.4} rad for the worse law");
    assert!(tilt <= worst, "max tilt {tilt} with swaps, {worst} for the worse law alone");
    let mut ms: Vec<f64> = latencies.iter().map(|l| l.1).collect();
    ms.sort_by(f64::total_cmp);
    let mut steps: Vec<u64> = latencies.iter().map(|l| l.0).collect();
    steps.sort();
    eprintln!(
        "swap request to active (at 2x real time): median {} steps, {:.1} ms; all {latencies:?}",
        steps[steps.len() / 2],
        ms[ms.len() / 2]
    );
}
