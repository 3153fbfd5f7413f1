//! Issue 27: no flag or value panics or hangs `ballbot`. A factor or duration out of range is
//! refused by the command line naming the flag (so is a `sweep --movers` count that is not `N`
//! or `MIN-MAX`), a run paced to a standstill ends on SIGINT or
//! SIGTERM within a second, a closed stdout ends the command quietly, and a live run's id
//! cannot be taken by a second run.

mod cosim_common;

use cosim_common::*;
use std::io::{BufRead, BufReader};
use std::os::unix::process::ExitStatusExt;
use std::process::Stdio;
use std::time::{Duration, Instant};

#[test]
fn a_realtime_factor_that_is_not_finite_and_positive_is_refused_naming_the_flag() {
    let dir = TestDir::new("flags-realtime");
    for factor in ["0", "nan", "-1", "inf"] {
        let out = dir.join(factor);
        let args = ["--realtime", factor, "--duration", "0.1", "--no-mcap"];
        let done = run_scenario(&scenario("rest_to_rest"), &out, &args);
        assert_eq!(done.status.code(), Some(2), "--realtime {factor}: {}", done.stderr);
        let expected = format!("invalid value '{factor}' for '--realtime [<F>]'");
        assert!(done.stderr.contains(&expected), "--realtime {factor}: {}", done.stderr);
        assert!(done.stderr.contains("is not a finite number > 0"), "{}", done.stderr);
        assert!(!done.stderr.contains("panicked"), "{}", done.stderr);
        assert!(!out.exists(), "--realtime {factor}: nothing written");
    }
}

#[test]
fn a_zero_duration_is_blamed_on_the_flag_not_the_scenario_file() {
    let dir = TestDir::new("flags-duration");
    // Zero, and positive but shorter than the file's control period: the flag both times.
    for (duration, expected) in [
        ("0", "invalid value '0' for '--duration <DURATION>'"),
        ("0.0001", "--duration 0.0001: control_period_s = 0.001 must be <= duration_s"),
    ] {
        let args = ["--duration", duration, "--in-process"];
        let done = run_scenario(&scenario("rest_to_rest"), &dir.join(duration), &args);
        assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
        assert!(done.stderr.contains(expected), "{expected}: {}", done.stderr);
        assert!(!done.stderr.contains("rest_to_rest.toml"), "not the file: {}", done.stderr);
    }
}

#[test]
fn a_mover_count_that_is_not_n_or_min_max_is_refused_naming_the_flag() {
    let dir = TestDir::new("flags-movers");
    let path = scenario("indoor_rrt_cone");
    for (movers, expected) in [
        ("3-1", "`3-1`: the range's first count 3 is larger than its last 1"),
        ("x", "`x` is not a mover count: expected N or MIN-MAX (e.g. 2 or 1-3)"),
        ("1-", "`1-` is not a mover count"),
    ] {
        let out = dir.join(movers);
        let (path_arg, out_arg) = (path.to_str().unwrap(), out.to_str().unwrap());
        let done = run(&["sweep", path_arg, "--seeds", "1", "--movers", movers, "--out", out_arg]);
        assert_eq!(done.status.code(), Some(2), "--movers {movers}: {}", done.stderr);
        let flag = format!("invalid value '{movers}' for '--movers <N|MIN-MAX>'");
        assert!(done.stderr.contains(&flag), "--movers {movers}: {}", done.stderr);
        assert!(done.stderr.contains(expected), "{expected}: {}", done.stderr);
        assert!(!done.stderr.contains("panicked"), "{}", done.stderr);
        assert!(!out.exists(), "--movers {movers}: nothing written");
    }
}

/// A run paced at 1e-9 of real time waits 11 days for its second step; SIGINT and SIGTERM end
/// it within a second, with every component.
#[test]
fn a_run_paced_to_a_standstill_ends_on_sigint_and_sigterm_within_a_second() {
    let _serial = serial();
    let dir = TestDir::new("flags-standstill");
    for sig in ["INT", "TERM"] {
        let out = dir.join(sig);
        let extra = ["--no-mcap", "--realtime", "1e-9"];
        let mut live = Live::run(&scenario("rest_to_rest"), &out, &extra);
        live.wait_for("all components ready", Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(300));
        let pid = live.child.id();
        let components: Vec<u32> = children(pid).into_iter().map(|(p, _)| p).collect();
        assert_eq!(components.len(), 4, "plant, estimator, planner, controller");
        let sent = Instant::now();
        signal(pid, sig);
        let (status, stderr) = live.finish(Duration::from_secs(10));
        let took = sent.elapsed();
        assert!(took < Duration::from_secs(1), "SIG{sig}: ended after {took:?}:\n{stderr}");
        assert_eq!(status.code(), Some(2), "SIG{sig}: {stderr}");
        assert!(stderr.contains("terminated (SIGINT/SIGTERM) at step 1"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(components.iter().all(|p| !alive(*p)), "SIG{sig}: a component outlived the run");
        let summary = summary(&out);
        assert_eq!(summary["outcome"], "interrupted", "{summary}");
        assert!(summary["reason"].as_str().unwrap().starts_with("terminated (SIGINT/SIGTERM)"));
    }
}

/// An in-process run as long as an hour of simulated time: SIGINT and SIGTERM end it within a
/// second, with its summary (`outcome` interrupted) and its log up to the step it ended at.
#[test]
fn an_in_process_run_ends_on_sigint_and_sigterm_with_its_summary() {
    let _serial = serial();
    let dir = TestDir::new("flags-in-process-signal");
    for sig in ["INT", "TERM"] {
        let out = dir.join(sig);
        let extra = ["--in-process", "--duration", "3600"];
        let mut live = Live::run(&scenario("rest_to_rest"), &out, &extra);
        live.wait_for("Rerun: off", Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(500));
        let sent = Instant::now();
        signal(live.child.id(), sig);
        let (status, stderr) = live.finish(Duration::from_secs(10));
        let took = sent.elapsed();
        assert!(took < Duration::from_secs(1), "SIG{sig}: ended after {took:?}:\n{stderr}");
        assert_eq!(status.code(), Some(2), "SIG{sig}: {stderr}");
        assert!(stderr.contains("interrupted (SIGINT/SIGTERM)"), "{stderr}");
        let summary = summary(&out);
        assert_eq!(summary["outcome"], "interrupted", "{summary}");
        let steps = summary["steps"].as_u64().unwrap();
        assert!(steps > 0 && steps < 3_600_000, "SIG{sig}: {steps} steps");
        let log = Log::read(&out.join("run.mcap"));
        assert_eq!(log.of("/command").len() as u64, steps, "every step it ran is in the log");
    }
    let refused =
        run_scenario(&scenario("rest_to_rest"), &dir.join("rt"), &["--in-process", "--realtime"]);
    assert_eq!(refused.status.code(), Some(2), "{}", refused.stderr);
    assert!(
        refused.stderr.contains("'--in-process' cannot be used with '--realtime"),
        "{}",
        refused.stderr
    );
}

/// `ballbot run ... | head -1`: the command ends when its stdout is closed, without a panic,
/// and the run it finished is written.
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    let dir = TestDir::new("flags-pipe");
    let out = dir.join("run");
    let mut child = ballbot()
        .args(["run", scenario("rest_to_rest").to_str().unwrap(), "--out"])
        .arg(&out)
        .args(["--rerun", "off", "--in-process", "--duration", "0.5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    assert!(first.starts_with("run.mcap: "), "{first}");
    // The reader is dropped: stdout is closed, as `head -1` closes it.
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        output.status.success() || output.status.signal() == Some(libc::SIGPIPE),
        "{:?}: {stderr}",
        output.status
    );
    assert!(out.join("summary.json").exists(), "the run was written before the pipe broke");
}

#[test]
fn the_run_id_of_a_live_run_cannot_be_taken() {
    let _serial = serial();
    let dir = TestDir::new("flags-run-id");
    let id = format!("taken-{}", std::process::id());
    let file = scenario("rest_to_rest");
    let extra = ["--no-mcap", "--realtime", "--run-id", &id];
    let mut first = Live::run(&file, &dir.join("first"), &extra);
    first.wait_for("all components ready", Duration::from_secs(60));
    let second = run_scenario(&file, &dir.join("second"), &["--no-mcap", "--run-id", &id]);
    assert_eq!(second.status.code(), Some(2), "{}", second.stderr);
    let expected =
        format!("run id `{id}` is taken by a live run (supervisor pid {})", first.child.id());
    assert!(second.stderr.contains(&expected), "{}", second.stderr);
    assert!(!second.stderr.contains("all components ready"), "{}", second.stderr);
    signal(first.child.id(), "INT");
    let (status, stderr) = first.finish(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "the first run went on until interrupted: {stderr}");
}
