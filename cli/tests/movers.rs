//! Issue 32, moving obstacles: `scenarios/indoor_movers.toml` (scenario 3's room, two people of
//! radius 0.25 m crossing the robot's planned path at 0.4 m/s). Under HSMC-ESO with
//! `[safety] filter = "tilt+obstacles"` the robot keeps its footprint off the people and the
//! furniture (`min_clearance_m >= 0`, no relaxed obstacle row) and reaches the goal; with the
//! tilt filter only the same run walks into them. The movers are recorded on `/obstacles` (read
//! back by the PyPI `mcap` reader with Foxglove's own classes), drawn in Rerun (`world/movers`,
//! read back by `rerun rrd print`), and a run as separate processes is bit-identical to the
//! in-process one.

mod cosim_common;

use bus::samples::command_flags;
use controller::config::SafetyMode;
use cosim_common::*;
use recording::testing::{RERUN_CLI, require_tool};
use report::RunTrace;
use sim::Scenario;
use sim::lockstep::run_in_process;
use sim::metrics::Summary;
use std::process::Command;

fn movers_scenario(filter: SafetyMode) -> Scenario {
    let mut scenario = Scenario::load(&scenario("indoor_movers")).expect("scenario");
    scenario.safety.filter = filter;
    scenario
}

fn run_traced(scenario: &Scenario) -> (Summary, RunTrace) {
    let mut trace = RunTrace::new();
    let summary = run_in_process(scenario, &mut trace).expect("run");
    (summary, trace)
}

#[test]
fn the_obstacle_barrier_keeps_the_robot_off_the_people_and_it_still_arrives() {
    let scenario = movers_scenario(SafetyMode::TiltObstacles);
    let (summary, trace) = run_traced(&scenario);
    let clearance = summary.min_clearance_m.expect("a run with movers has a clearance");
    let from_movers = trace.mover_clearance(&scenario);
    let relaxed = trace.commands_flagged(command_flags::OBSTACLE_RELAXED);
    let fallback = trace.commands_flagged(command_flags::QP_FALLBACK);
    println!(
        "tilt+obstacles: min_clearance_m {clearance:.4} (movers {from_movers:.4}), arrival {:?} s, \
         {relaxed} relaxed steps",
        summary.time_to_goal_s
    );
    assert!(clearance >= 0.0 && from_movers >= 0.0, "{clearance} {from_movers}");
    assert!(clearance <= from_movers, "min_clearance_m counts the movers");
    assert!(summary.time_to_goal_s.is_some_and(|t| t < scenario.duration_s), "{summary:?}");
    assert_eq!((relaxed, fallback, summary.faults), (0, 0, 0));

    // The same run with the tilt filter only: nothing keeps the robot off the people.
    let tilt = movers_scenario(SafetyMode::Tilt);
    let (unguarded, trace) = run_traced(&tilt);
    let unguarded_movers = trace.mover_clearance(&tilt);
    println!(
        "tilt only: min_clearance_m {:.4} (movers {unguarded_movers:.4}), arrival {:?} s",
        unguarded.min_clearance_m.unwrap(),
        unguarded.time_to_goal_s
    );
    assert!(unguarded.time_to_goal_s.is_some(), "it walks through them to the goal");
    assert!(unguarded_movers < -0.1, "the people cross the static plan: {unguarded_movers}");
    assert!(unguarded.min_clearance_m.unwrap() <= unguarded_movers);
}

/// What `check_obstacles.py` reads from the `/obstacles` channel of `mcap`.
fn obstacles_channel(mcap: &std::path::Path) -> serde_json::Value {
    let script = root().join("cli/tests/movers/check_obstacles.py");
    let output = Command::new("python3").arg(&script).arg(mcap).output().expect("python3");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("check_obstacles.py prints JSON")
}

fn python_has_foxglove_schemas() -> bool {
    let import = "import mcap, foxglove_schemas_protobuf";
    Command::new("python3").args(["-c", import]).output().is_ok_and(|o| o.status.success())
}

#[test]
fn movers_are_recorded_shown_and_identical_in_and_out_of_process() {
    let _turn = serial();
    let dir = TestDir::new("movers");
    let path = scenario("indoor_movers");
    let (multi, single) = (dir.join("multi"), dir.join("in-process"));
    run_scenario(&path, &multi, &[]).assert_ok("ballbot run");
    let (scenario_arg, single_arg) = (path.to_str().unwrap(), single.to_str().unwrap());
    run(&["run", scenario_arg, "--out", single_arg, "--in-process", "--rerun", "save"])
        .assert_ok("--in-process");
    let (a, b) = (Log::read(&multi.join("run.mcap")), Log::read(&single.join("run.mcap")));
    assert_same_samples(&a, &b, "indoor_movers, processes against in process");
    assert_eq!(a.steps("/truth").len(), 40_001);
    let (sa, sb) = (summary(&multi), summary(&single));
    assert_eq!(sa["min_clearance_m"], sb["min_clearance_m"]);
    assert!(sa["min_clearance_m"].as_f64().unwrap() >= 0.0, "{sa}");

    // `/obstacles`: every 0.1 s of simulated time, each mover where the scenario puts it.
    if require_tool(
        "python3 with the PyPI packages mcap and foxglove-schemas-protobuf==0.4.0",
        python_has_foxglove_schemas(),
    ) {
        let scenario = Scenario::load(&path).unwrap();
        let config = scenario.planner.as_ref().unwrap();
        let channel = obstacles_channel(&multi.join("run.mcap"));
        assert_eq!(channel, obstacles_channel(&single.join("run.mcap")), "the same in process");
        assert_eq!(channel["schema"], "foxglove.SceneUpdate");
        let messages = channel["messages"].as_array().unwrap();
        assert_eq!(messages.len(), 401, "40 s at 10 Hz, both ends");
        for (k, message) in messages.iter().enumerate() {
            let t_ns = message["log_time_ns"].as_u64().unwrap();
            assert_eq!(t_ns, k as u64 * 100_000_000, "message {k}");
            let entities = message["entities"].as_array().unwrap();
            assert_eq!(entities.len(), config.movers.len());
            for (i, (e, m)) in entities.iter().zip(&config.movers).enumerate() {
                assert_eq!(e["id"], format!("mover/{i}"));
                let c = m.at(k as f64 * 0.1, &config.map).centre;
                let got = [0, 1].map(|j| e["centre"][j].as_f64().unwrap());
                assert!((got[0] - c[0]).abs() < 1e-9 && (got[1] - c[1]).abs() < 1e-9, "{k}: {e}");
                assert_eq!(e["size"][0].as_f64().unwrap(), 2.0 * m.radius);
            }
        }
    }

    // Rerun: `world/movers`, a cylinder per mover, every 0.1 s.
    let printed = Command::new("rerun").args(["rrd", "print"]).arg(single.join("run.rrd")).output();
    if require_tool(RERUN_CLI, printed.as_ref().is_ok_and(|o| o.status.success())) {
        let text = String::from_utf8_lossy(&printed.unwrap().stdout).into_owned();
        let rows: usize = text
            .lines()
            .filter(|l| l.contains("- /world/movers -") && l.contains("Cylinders3D:centers"))
            .filter_map(|l| l.split(" with ").nth(1)?.split(' ').next()?.parse::<usize>().ok())
            .sum();
        assert_eq!(rows, 401, "{text}");
    }
}

/// `ballbot sweep <scenario 3 with the obstacle filter> --seeds 10 --movers N --max-push 0`:
/// `sweep.json`'s runs.
fn mover_sweep(dir: &TestDir, movers: &str) -> serde_json::Value {
    let path = scenario_variant(dir, &format!("cone-{movers}.toml"), "indoor_rrt_cone", |t| {
        set(t, "safety", "filter", "tilt+obstacles");
    });
    let out = dir.join(&format!("sweep-{movers}"));
    let (path_arg, out_arg) = (path.to_str().unwrap(), out.to_str().unwrap());
    let args = ["sweep", path_arg, "--seeds", "10", "--max-push", "0", "--movers", movers];
    run(&[&args[..], &["--controllers", "hsmc-eso", "--out", out_arg]].concat())
        .assert_ok("the sweep");
    let text = std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json");
    serde_json::from_str(&text).expect("json")
}

#[test]
fn a_sweep_adds_seeded_movers_that_the_clearance_counts() {
    let _turn = serial();
    let dir = TestDir::new("movers-sweep");
    let (none, two) = (mover_sweep(&dir, "0"), mover_sweep(&dir, "2"));
    let clearances = |json: &serde_json::Value| -> Vec<f64> {
        let runs = json["runs"].as_array().expect("runs");
        runs.iter().map(|r| r["result"]["min_clearance_m"].as_f64().unwrap()).collect()
    };
    let variations = two["variations"].as_array().unwrap();
    assert_eq!(variations.len(), 10);
    assert!(variations.iter().all(|v| v["movers"].as_array().unwrap().len() == 2), "{two}");
    assert!(none["variations"][0].get("movers").is_none(), "no movers unless asked");
    let (a, b) = (clearances(&none), clearances(&two));
    // The same robots and noise, no push: two people in the room take clearance away.
    let closer = a.iter().zip(&b).filter(|(x, y)| y < x).count();
    let touched = b.iter().filter(|c| **c < 0.0).count();
    println!("--movers 2 over 10 seeds: {closer} runs come closer, {touched} touch (min {b:?})");
    assert!(closer >= 4, "two people in the room come closer than the furniture in most runs");
}

/// `ballbot sweep --write-scenarios`: a sweep run's written scenario, run with `ballbot run`,
/// is that run again (a push, varied masses and two people): its summary's numbers are the
/// sweep's, bit for bit, so a failing seed can be looked at with its MCAP and Rerun logs.
#[test]
fn a_sweep_run_repeats_from_its_written_scenario() {
    let _turn = serial();
    let dir = TestDir::new("movers-replay");
    let path = scenario_variant(&dir, "cone.toml", "indoor_rrt_cone", |t| {
        set(t, "safety", "filter", "tilt+obstacles");
    });
    let out = dir.join("sweep");
    let (path_arg, out_arg) = (path.to_str().unwrap(), out.to_str().unwrap());
    let args = ["sweep", path_arg, "--seeds", "1", "--first-seed", "42", "--movers", "2"];
    let rest = ["--duration", "12", "--controllers", "pd-eso", "--write-scenarios", "--out"];
    run(&[&args[..], &rest[..], &[out_arg]].concat()).assert_ok("the sweep");
    let text = std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json");
    let swept: serde_json::Value = serde_json::from_str(&text).expect("json");
    let written = out.join("scenarios").join("seed-42-pd-eso.toml");
    let replay = dir.join("replay");
    run_scenario(&written, &replay, &["--in-process"]).assert_ok("the written scenario");
    let (swept, replayed) = (&swept["runs"][0]["result"], summary(&replay));
    for key in ["min_clearance_m", "max_tilt_rad", "peak_torque_nm", "rms_torque_nm"] {
        let (a, b) = (swept[key].as_f64(), replayed[key].as_f64());
        assert!(a.is_some() && a == b, "{key}: sweep {a:?}, replayed {b:?}");
    }
    assert_eq!(swept["metrics"], replayed["metrics"], "the ISE/ITSE/IAE/ITAE of every output");
}

/// `indoor_movers.toml` with `[planner] replan = true`, written into `dir`.
fn replanning_scenario(dir: &TestDir) -> std::path::PathBuf {
    let text = std::fs::read_to_string(scenario("indoor_movers")).unwrap();
    let path = dir.join("indoor_movers_replan.toml");
    std::fs::write(&path, text.replacen("[planner]\n", "[planner]\nreplan = true\n", 1)).unwrap();
    path
}

#[test]
fn replanning_keeps_the_robot_off_the_people_it_arrives_and_runs_alike_in_and_out_of_process() {
    let _turn = serial();
    let dir = TestDir::new("movers-replan");
    let path = replanning_scenario(&dir);
    let scenario = Scenario::load(&path).expect("scenario");
    assert!(scenario.planner.as_ref().is_some_and(|p| p.replan));
    let (outcome, trace) = run_traced(&scenario);
    let clearance = outcome.min_clearance_m.expect("a run with movers has a clearance");
    let from_movers = trace.mover_clearance(&scenario);
    let fallback = trace.commands_flagged(command_flags::QP_FALLBACK);
    println!(
        "replanning: min_clearance_m {clearance:.4} (movers {from_movers:.4}), arrival {:?} s",
        outcome.time_to_goal_s
    );
    assert!(clearance >= 0.0 && from_movers >= 0.0, "{clearance} {from_movers}");
    assert!(outcome.time_to_goal_s.is_some_and(|t| t < scenario.duration_s), "{outcome:?}");
    assert_eq!((fallback, outcome.faults), (0, 0));
    // The replanned reference is not the static plan's.
    let static_plan = sim::reference::ReferenceSource::plan(&scenario).unwrap();
    let differs = trace.reference.iter().any(|r| {
        let s = static_plan.at(r.header.sim_time);
        (s.q[0] - r.q[0]).abs() > 0.05 || (s.q[1] - r.q[1]).abs() > 0.05
    });
    assert!(differs, "the reference goes around the people");

    let (multi, single) = (dir.join("multi"), dir.join("in-process"));
    run_scenario(&path, &multi, &[]).assert_ok("ballbot run");
    let (scenario_arg, single_arg) = (path.to_str().unwrap(), single.to_str().unwrap());
    run(&["run", scenario_arg, "--out", single_arg, "--in-process"]).assert_ok("--in-process");
    let (a, b) = (Log::read(&multi.join("run.mcap")), Log::read(&single.join("run.mcap")));
    assert_same_samples(&a, &b, "indoor_movers replanned, processes against in process");
    assert_eq!(summary(&multi)["min_clearance_m"], summary(&single)["min_clearance_m"]);
}
