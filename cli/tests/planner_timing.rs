//! Issue 32, "the planner's compute time is recorded on the wall-clock channels and its deadline
//! enforced like every stage's": with online replanning (`[planner] replan = true`) each cycle's
//! solve time is a `ballbot.PlannerTiming` on `/timing/planner/wall` (one per cycle, read back
//! by the PyPI `mcap` reader) and `plots/timing/planner` in Rerun (`rerun rrd print`), in a run
//! as processes and in one process alike, while every deterministic channel stays bit-identical
//! between the two; a replanning cycle made slower than `[timing] step_deadline_ms` (a `slow`
//! fault of the planner at the cycle's first step) is a deadline miss of the planner, the
//! policy's fallback commands that step, and the run goes on to its end.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use recording::testing::{RERUN_CLI, require_tool};
use sim::InstanceId;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Control steps per replanning cycle: `indoor_movers.toml` at 1 kHz, `replan_rate_hz` 10.
const STEPS_PER_CYCLE: u64 = 100;

/// `indoor_movers.toml` replanned online, `duration` s long, with `faults`.
fn replanning(dir: &TestDir, file: &str, duration: f64, faults: Vec<toml::Value>) -> PathBuf {
    scenario_variant(dir, file, "indoor_movers", |t| {
        set(t, "planner", "replan", true);
        t.insert("duration_s".into(), duration.into());
        if !faults.is_empty() {
            t.insert("faults".into(), toml::Value::Array(faults));
        }
    })
}

/// What `read_planner_timing.py` reads from `/timing/planner/wall` of `mcap`.
fn planner_channel(mcap: &Path) -> serde_json::Value {
    let script = root().join("cli/tests/planner_timing/read_planner_timing.py");
    let output = Command::new("python3").arg(&script).arg(mcap).output();
    let output =
        output.expect("python3 (CI installs: pip install mcap mcap-protobuf-support protobuf)");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("read_planner_timing.py prints JSON")
}

/// Checks one planner timing per cycle of a run of `steps` steps, in cycle order, each at its
/// cycle's first step, from the planner, with a positive solve time; returns the solve times
/// \[ns\].
fn assert_one_timing_per_cycle(channel: &serde_json::Value, steps: u64, what: &str) -> Vec<u64> {
    assert_eq!(channel["schema"], "ballbot.PlannerTiming", "{what}");
    let messages = channel["messages"].as_array().unwrap();
    let cycles = steps / STEPS_PER_CYCLE + 1;
    assert_eq!(messages.len() as u64, cycles, "{what}: one per cycle, both ends");
    let mut solves = Vec::new();
    for (c, m) in messages.iter().enumerate() {
        let c = c as u64;
        assert_eq!(m["cycle"].as_u64(), Some(c), "{what}: {m}");
        assert_eq!(m["step"].as_u64(), Some(c * STEPS_PER_CYCLE), "{what}: {m}");
        assert_eq!(m["sender"].as_u64(), Some(InstanceId::PLANNER.0), "{what}: {m}");
        let solve_ns = m["solve_ns"].as_u64().unwrap();
        assert!(solve_ns > 0, "{what}: a solve takes time: {m}");
        solves.push(solve_ns);
    }
    solves
}

/// The rows logged to `plots/timing/planner` in the Rerun recording `rrd`, if the `rerun` CLI
/// is there.
fn rerun_planner_rows(rrd: &Path) -> Option<usize> {
    let printed = Command::new("rerun").args(["rrd", "print"]).arg(rrd).output();
    if !require_tool(RERUN_CLI, printed.as_ref().is_ok_and(|o| o.status.success())) {
        return None;
    }
    let text = String::from_utf8_lossy(&printed.unwrap().stdout).into_owned();
    let rows = text
        .lines()
        .filter(|l| l.contains("- /plots/timing/planner -") && l.contains("Scalars:scalars"))
        .filter_map(|l| l.split(" with ").nth(1)?.split(' ').next()?.parse::<usize>().ok())
        .sum();
    Some(rows)
}

#[test]
fn every_replanning_cycle_has_its_solve_time_on_the_wall_clock_channels_in_and_out_of_process() {
    let _turn = serial();
    let dir = TestDir::new("planner-timing");
    let path = replanning(&dir, "replan.toml", 3.0, Vec::new());
    let (multi, single) = (dir.join("multi"), dir.join("in-process"));
    for (out, extra) in [(&multi, &[][..]), (&single, &["--in-process"][..])] {
        let mut args = vec!["run", path.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(["--rerun", "save"]);
        args.extend(extra);
        run(&args).assert_ok("ballbot run with replanning");
    }
    let (a, b) = (Log::read(&multi.join("run.mcap")), Log::read(&single.join("run.mcap")));
    assert_same_samples(&a, &b, "replanning, processes against in process");
    assert_eq!(a.steps("/truth").len(), 3001);
    for (out, what) in [(&multi, "as processes"), (&single, "in process")] {
        let summary = summary(out);
        assert_eq!(summary["deadline_misses"], 0, "{what}: {summary}");
        let channel = planner_channel(&out.join("run.mcap"));
        let solves = assert_one_timing_per_cycle(&channel, 3000, what);
        let mut sorted = solves.clone();
        sorted.sort_unstable();
        println!(
            "{what}: {} cycles, median solve {:.2} ms",
            solves.len(),
            sorted[sorted.len() / 2] as f64 * 1e-6
        );
        if let Some(rows) = rerun_planner_rows(&out.join("run.rrd")) {
            assert_eq!(rows, solves.len(), "{what}: plots/timing/planner, a point per cycle");
        }
    }
}

#[test]
fn a_replanning_cycle_past_the_step_deadline_is_a_deadline_miss_of_the_planner() {
    let _turn = serial();
    let dir = TestDir::new("planner-slow-cycle");
    // Cycle 10 (from step 1000) takes 150 ms longer in the planner process; the deadline is
    // indoor_movers.toml's 100 ms, the policy its fallback.
    const SLOW: u64 = 10 * STEPS_PER_CYCLE;
    let mut fault = toml::Table::new();
    fault.insert("role".into(), "planner".into());
    fault.insert("step".into(), toml::Value::Integer(SLOW as i64));
    fault.insert("kind".into(), "slow".into());
    fault.insert("ms".into(), 150.0.into());
    let path = replanning(&dir, "slow-cycle.toml", 2.0, vec![toml::Value::Table(fault)]);
    let out = dir.join("slow");
    run_scenario(&path, &out, &[]).assert_ok("a replanning run with a slow cycle");
    let summary = summary(&out);
    assert_eq!(summary["steps"], 2000, "the run went on to its end: {summary}");
    assert_eq!(summary["deadline_misses"], 1, "{summary}");
    let log = Log::read(&out.join("run.mcap"));
    let misses = log.events_of(EventKind::DeadlineMiss);
    assert_eq!(misses.len(), 1, "{misses:?}");
    let (step, _, subject, text) = &misses[0];
    assert_eq!((*step, *subject), (SLOW, InstanceId::PLANNER.0), "the planner is blamed");
    assert!(
        text.starts_with(&format!("no reference, command for step {SLOW}"))
            && text.ends_with("(from the planner)"),
        "{text}"
    );
    let fallbacks: Vec<u64> = log.events_of(EventKind::Fallback).iter().map(|e| e.0).collect();
    assert_eq!(fallbacks, [SLOW], "the policy's fallback commands the late step");
    assert!(log.events_of(EventKind::ComponentFault).is_empty(), "late is not hung");
    // The late step's reference is the supervisor's standby planner's, replanned alike.
    let reference = &log.of("/reference")[SLOW as usize];
    assert_eq!(reference.step().unwrap(), SLOW);
    assert_eq!(reference.u64("sender").unwrap(), InstanceId::SUPERVISOR.0);
    assert_eq!(log.steps("/truth").len(), 2001);
    assert_one_timing_per_cycle(&planner_channel(&out.join("run.mcap")), 2000, "slow cycle");
}
