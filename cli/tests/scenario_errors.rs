//! Issue 5, "Show": a malformed scenario file and an invalid value each give a clear message
//! (file:line:column for syntax, the field for a value), exit code 2, and start no process.

mod cosim_common;

use cosim_common::*;
use std::time::{Duration, Instant};

/// Runs `ballbot run <file>` watching its children; returns (exit code, stderr, children seen).
fn run_bad(dir: &TestDir, name: &str, text: &str) -> (Option<i32>, String, usize, bool) {
    let path = dir.join(&format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let out = dir.join(&format!("out-{name}"));
    let started = Instant::now();
    let mut live = Live::start(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        "off",
    ]);
    let pid = live.child.id();
    let mut seen = 0;
    while live.child.try_wait().unwrap().is_none() {
        seen = seen.max(children(pid).len());
        assert!(started.elapsed() < Duration::from_secs(10), "{name}: still running");
    }
    let (status, stderr) = live.finish(Duration::from_secs(5));
    (status.code(), stderr, seen, out.exists())
}

#[test]
fn a_missing_file_is_refused_naming_it_and_its_cause_once() {
    let dir = TestDir::new("scenario-missing");
    let missing = dir.join("missing.toml");
    let live = Live::start(&["run", missing.to_str().unwrap(), "--rerun", "off"]);
    let (status, stderr) = live.finish(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&format!("cannot read scenario {}", missing.display())), "{stderr}");
    assert_eq!(stderr.matches("No such file or directory").count(), 1, "{stderr}");
}

#[test]
fn a_malformed_file_is_refused_with_its_line_and_column() {
    let dir = TestDir::new("scenario-syntax");
    let text = "name = \"broken\"\nduration_s = 20.0\ncontrol_period_s = = 0.001\n";
    let (code, stderr, children, out) = run_bad(&dir, "syntax", text);
    assert_eq!(code, Some(2), "{stderr}");
    let expected = format!("{}:3:20:", dir.join("syntax.toml").display());
    assert!(stderr.contains(&expected), "file:line:column of the second `=`:\n{stderr}");
    assert_eq!((children, out), (0, false), "no process started, no output written");
}

#[test]
fn an_unknown_field_is_refused_with_its_line_and_column() {
    let dir = TestDir::new("scenario-field");
    let text = "name = \"unknown\"\nduration_s = 20.0\n\n[timing]\nstep_deadline = 5.0\n";
    let (code, stderr, children, out) = run_bad(&dir, "field", text);
    assert_eq!(code, Some(2), "{stderr}");
    let expected =
        format!("{}:5:1: unknown field `step_deadline`", dir.join("field.toml").display());
    assert!(stderr.contains(&expected), "{stderr}");
    assert_eq!((children, out), (0, false));
}

#[test]
fn an_invalid_value_is_refused_naming_the_field() {
    let dir = TestDir::new("scenario-value");
    let text = "name = \"invalid\"\nduration_s = 20.0\ncontrol_period_s = -0.001\n";
    let (code, stderr, children, out) = run_bad(&dir, "value", text);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("invalid value: control_period_s = -0.001 must be > 0"), "{stderr}");
    assert_eq!((children, out), (0, false));
    let text =
        "name = \"late\"\nduration_s = 2.0\n\n[[events]]\nat = 5.0\ncontroller = \"pd-eso\"\n";
    let (code, stderr, children, _) = run_bad(&dir, "swap", text);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("events[0].at = 5 must lie in [0, duration_s)"), "{stderr}");
    assert_eq!(children, 0);
}

#[test]
fn a_control_period_longer_than_the_duration_is_refused() {
    let dir = TestDir::new("scenario-period");
    let text = "name = \"long\"\nduration_s = 0.5\ncontrol_period_s = 1.0\n";
    let (code, stderr, children, out) = run_bad(&dir, "period", text);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("control_period_s = 1 must be <= duration_s = 0.5"), "{stderr}");
    assert_eq!((children, out), (0, false), "no process started, no output written");
}

#[test]
fn a_period_a_law_cannot_be_discretised_at_is_refused_naming_the_law() {
    let dir = TestDir::new("scenario-discretise");
    // At 10 ms the LQG yaw gain of HSMC-ESO and PD-ESO is unstable sampled (LQR-3D's still
    // holds); at 50 ms LQR-3D's too. Each message names the field that chose the law.
    let cases = [
        (
            "first",
            "[controller]\nlaw = \"hsmc-eso\"\n",
            0.01,
            "controller.law = \"hsmc-eso\"",
            "LQG yaw",
        ),
        (
            "fallback",
            "[controller]\nlaw = \"lqr-3d\"\n[timing]\nfallback_law = \"pd-eso\"\n",
            0.01,
            "timing.fallback_law = \"pd-eso\"",
            "LQG yaw",
        ),
        (
            "event",
            "[controller]\nlaw = \"lqr-3d\"\n[timing]\nfallback_law = \"lqr-3d\"\n\n\
             [[events]]\nat = 1.0\ncontroller = \"pd-eso\"\n",
            0.01,
            "events[0].controller = \"pd-eso\"",
            "LQG yaw",
        ),
        (
            "lqr",
            "[controller]\nlaw = \"lqr-3d\"\n[timing]\nfallback_law = \"lqr-3d\"\n",
            0.05,
            "controller.law = \"lqr-3d\"",
            "LQR-3D",
        ),
    ];
    for (name, tables, period, field, gain) in cases {
        let text =
            format!("name = \"{name}\"\nduration_s = 2.0\ncontrol_period_s = {period}\n{tables}");
        let (code, stderr, children, out) = run_bad(&dir, name, &text);
        assert_eq!(code, Some(2), "{name}: {stderr}");
        let expected =
            format!("invalid value: control_period_s = {period} is too long for {field}");
        assert!(stderr.contains(&expected), "{name}: {expected}:\n{stderr}");
        assert!(stderr.contains(&format!("the {gain} gain is unstable")), "{name}: {stderr}");
        assert_eq!((children, out), (0, false), "{name}: no process started, no run.mcap");
    }
}

/// Issue 27: `[controller]` refuses a key it does not have (it used to pass, and the run used
/// the default), `exec` among them, at the key's line and column.
#[test]
fn a_typo_under_controller_is_refused_at_its_line() {
    let dir = TestDir::new("scenario-controller-typo");
    for (name, table, at) in [
        (
            "theta",
            "[controller]\nlaw = \"pd-eso\"\nthta_max = 0.1\n",
            "6:1: unknown field `thta_max`",
        ),
        (
            "exec",
            "[controller]\nexec = [\"python3\", \"c.py\"]\ntau_mx = 5.0\n",
            "6:1: unknown field `tau_mx`",
        ),
        ("gains", "[controller]\n[controller.gains]\nk1 = 2.0\n", "5:13: unknown field `gains`"),
    ] {
        let text = format!("name = \"{name}\"\nduration_s = 2.0\n\n{table}");
        let (code, stderr, children, out) = run_bad(&dir, name, &text);
        assert_eq!(code, Some(2), "{name}: {stderr}");
        let expected = format!("{}:{at}", dir.join(&format!("{name}.toml")).display());
        assert!(stderr.contains(&expected), "{name}: {expected}:\n{stderr}");
        assert_eq!((children, out), (0, false), "{name}: no process started, nothing written");
    }
}

/// A scenario with one mover of these keys (`[[planner.movers]]`, from line 8).
fn with_mover(keys: &str) -> String {
    format!(
        "name = \"movers\"\nduration_s = 5.0\n\n[planner]\nmode = \"direct\"\ngoal = [1.0, 0.0]\n\n\
         [[planner.movers]]\n{keys}"
    )
}

#[test]
fn a_bad_mover_is_refused_with_its_line_or_its_rule() {
    let dir = TestDir::new("scenario-movers");
    let cases = [
        ("key", "radius = 0.25\nwaypoint = [[0.0, 1.0, 1.0]]\n", ":10:1: unknown field `waypoint`"),
        (
            "both",
            "radius = 0.25\nvelocity = [0.1, 0.0]\nwaypoints = [[0.0, 1.0, 1.0]]\n",
            ":8:1: a mover takes either `waypoints` or both `start` and `velocity`",
        ),
        ("radius", "radius = -1.0\nwaypoints = [[0.0, 1.0, 1.0]]\n", "planner.movers[0]: radius"),
        (
            "times",
            "radius = 0.2\nwaypoints = [[1.0, 1.0, 1.0], [0.5, 2.0, 1.0]]\n",
            "planner.movers[0]: waypoint times must increase: 1 then 0.5",
        ),
        (
            "outside",
            "radius = 0.2\nstart = [9.0, 0.0]\nvelocity = [0.3, 0.0]\n",
            "planner.movers[0]: start [9.0, 0.0] puts the disc outside the map",
        ),
    ];
    for (name, keys, expected) in cases {
        let (code, stderr, children, out) = run_bad(&dir, name, &with_mover(keys));
        assert_eq!(code, Some(2), "{name}: {stderr}");
        assert!(stderr.contains(expected), "{name}: expected {expected:?} in\n{stderr}");
        assert_eq!((children, out), (0, false), "{name}");
    }
}
