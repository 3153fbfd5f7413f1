//! The run's `[safety] filter = "tilt"`: one tilt barrier for whatever controller is active,
//! applied in the controller's own process after its step (a built-in law through
//! `sim::stages::ControllerStage`, your own through `protocol::serve`), recorded with the
//! nominal command and the `SAFETY_FILTERED` flag, and the same in and out of process.

mod cosim_common;

use bus::samples::command_flags;
use cosim_common::*;
use std::process::Command;

/// The tilt bound of the scenarios used here \[rad\].
const THETA_MAX: f64 = 0.1;

fn python() -> &'static str {
    let ok =
        Command::new("python3").args(["-c", "import ballbot"]).status().is_ok_and(|s| s.success());
    assert!(ok, "these tests need python3 with the ballbot package: pip install ./python");
    "python3"
}

/// `rest_to_rest` with `edit` and `[safety] filter = filter` (absent for `None`).
fn variant(
    dir: &TestDir,
    file: &str,
    filter: Option<&str>,
    edit: impl FnOnce(&mut toml::Table),
) -> std::path::PathBuf {
    scenario_variant(dir, file, "rest_to_rest", |t| {
        if let Some(filter) = filter {
            set(t, "safety", "filter", filter);
        }
        edit(t);
    })
}

#[test]
fn a_python_controller_that_tips_the_robot_over_stays_inside_the_bound_under_the_filter() {
    let _turn = serial();
    let py = python();
    let dir = TestDir::new("safety-steady-torque");
    let exec = toml::Value::Array(
        [py, "cli/tests/python/steady_torque.py"].iter().map(|s| toml::Value::from(*s)).collect(),
    );
    let mut peaks = Vec::new();
    for filter in [None, Some("tilt")] {
        let name = filter.unwrap_or("off");
        let scenario = variant(&dir, &format!("{name}.toml"), filter, |t| {
            set(t, "controller", "exec", exec.clone());
        });
        let out = dir.join(name);
        run_scenario(&scenario, &out, &["--duration", "1.5"]).assert_ok(name);
        let log = Log::read(&out.join("run.mcap"));
        let commands = log.of("/command");
        let filtered = commands_flagged(&log, command_flags::SAFETY_FILTERED);
        let nominal_kept =
            commands.iter().all(|m| m.f64s::<3>("nominal_tau_v").unwrap() == [3.0, 0.0, 0.0]);
        assert!(nominal_kept, "{name}: the log keeps the controller's own command as the nominal");
        peaks.push(max_tilt(&log));
        println!(
            "filter {name}: peak tilt {:.4} rad, {filtered} of {} commands filtered",
            max_tilt(&log),
            commands.len()
        );
        if filter.is_some() {
            assert!(filtered > 100, "the filter acts: {filtered}");
        } else {
            assert_eq!(filtered, 0);
        }
    }
    assert!(peaks[0] > THETA_MAX, "without the filter the robot leaves the bound: {}", peaks[0]);
    assert!(peaks[1] <= THETA_MAX + 1e-3, "with it, it stays inside: {}", peaks[1]);
}

#[test]
fn a_filtered_built_in_law_is_bit_identical_in_and_out_of_process() {
    let _turn = serial();
    let dir = TestDir::new("safety-in-and-out");
    let scenario = variant(&dir, "pd.toml", Some("tilt"), |t| {
        set(t, "controller", "law", "pd-eso");
    });
    let (multi, inproc) = (dir.join("multi"), dir.join("in-process"));
    run_scenario(&scenario, &multi, &["--duration", "6"]).assert_ok("multi-process");
    run_scenario(&scenario, &inproc, &["--duration", "6", "--in-process"]).assert_ok("in process");
    let (a, b) = (Log::read(&multi.join("run.mcap")), Log::read(&inproc.join("run.mcap")));
    assert_same_samples(&a, &b, "[safety] filter = \"tilt\", multi-process vs in-process");
    let filtered = commands_flagged(&a, command_flags::SAFETY_FILTERED);
    // PD-ESO follows scenario 1's reference out of the cone (0.164 rad); filtered, it stays in.
    assert!(filtered > 0, "the filter acts on PD-ESO");
    assert!(max_tilt(&a) <= THETA_MAX + 1e-3, "PD-ESO filtered: {}", max_tilt(&a));
}
