//! Bring your own controller: a Python controller (package `ballbot`, `pip install ./python`)
//! and a Rust one (crate `examples/rust-lqr`) in the lockstep, from the scenario, swapped into a
//! live run from a second process, and attached by hand; faulty ones handled like built-in
//! laws; two runs with their own controllers side by side.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// The Python port of PD-ESO, relative to the workspace root (the runs' working directory).
const PD_ESO_PY: &str = "examples/python/pd_eso.py";

/// `python3`, which must import the `ballbot` package (`.ci/run` installs it).
fn python() -> &'static str {
    let ok =
        Command::new("python3").args(["-c", "import ballbot"]).status().is_ok_and(|s| s.success());
    assert!(ok, "these tests need python3 with the ballbot package: pip install ./python");
    "python3"
}

/// The Rust example controller, built (in the profile of this test) as a user would build it.
fn rust_example() -> PathBuf {
    let ballbot = Path::new(env!("CARGO_BIN_EXE_ballbot"));
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "--quiet", "-p", "lqr-example"]).current_dir(root());
    if ballbot.parent().and_then(Path::file_name).is_some_and(|p| p == "release") {
        build.arg("--release");
    }
    let status = build.status().expect("run cargo");
    assert!(status.success(), "cargo build -p lqr-example failed");
    ballbot.with_file_name("lqr-example")
}

fn argv(items: &[&str]) -> toml::Value {
    toml::Value::Array(items.iter().map(|s| toml::Value::from(*s)).collect())
}

/// Scenario `base` with `[controller] exec = argv`.
fn with_exec(dir: &TestDir, file: &str, base: &str, command: &[&str]) -> PathBuf {
    scenario_variant(dir, file, base, |t| set(t, "controller", "exec", argv(command)))
}

/// Scenario `base` whose controller swaps at `at` to the external `command`.
fn swapping_to(dir: &TestDir, file: &str, base: &str, at: f64, command: &[&str]) -> PathBuf {
    scenario_variant(dir, file, base, |t| {
        let mut swap = toml::Table::new();
        swap.insert("at".into(), at.into());
        swap.insert("exec".into(), argv(command));
        t.insert("events".into(), toml::Value::Array(vec![toml::Value::Table(swap)]));
    })
}

/// The largest difference of any value of `topic` between two logs, and how many samples are
/// bit-identical; panics if their steps or senders differ.
fn difference(a: &Log, b: &Log, topic: &str) -> (f64, usize) {
    let (x, y) = (a.of(topic), b.of(topic));
    assert_eq!(x.len(), y.len(), "{topic}: sample count");
    let mut worst = 0.0f64;
    let mut identical = 0;
    for (m, n) in x.iter().zip(y) {
        assert_eq!((m.step(), m.u64("sender")), (n.step(), n.u64("sender")), "{topic}");
        let (bm, bn) = (bits(m), bits(n));
        identical += usize::from(bm == bn);
        for ((name, u), (_, v)) in bm.iter().zip(&bn) {
            if name == "step" || name == "sender" || name == "flags" {
                continue;
            }
            for (p, q) in u.iter().zip(v) {
                worst = worst.max((f64::from_bits(*p) - f64::from_bits(*q)).abs());
            }
        }
    }
    (worst, identical)
}

/// Runs `external` (multi-process) and the built-in `law` (in process) over scenario 1 with the
/// robot of Table 1 overridden by `params` (`[params]`), and checks that every truth sample
/// agrees within 1e-9.
fn reproduces(name: &str, external: &[&str], law: &str, params: &[(&str, f64)]) {
    let dir = TestDir::new(name);
    let robot = |t: &mut toml::Table| {
        for &(field, value) in params {
            set(t, "params", field, value);
        }
    };
    let scenario = scenario_variant(&dir, "external.toml", "rest_to_rest", |t| {
        robot(t);
        set(t, "controller", "exec", argv(external));
    });
    let base = scenario_variant(&dir, "builtin.toml", "rest_to_rest", robot);
    let (own, builtin) = (dir.join("own"), dir.join("builtin"));
    run_scenario(&scenario, &own, &[]).assert_ok("run with the external controller");
    run_scenario(&base, &builtin, &["--in-process", "--controller", law]).assert_ok(law);
    let (a, b) = (Log::read(&own.join("run.mcap")), Log::read(&builtin.join("run.mcap")));
    assert_eq!(a.of("/truth").len(), 25_001, "the whole of scenario 1");
    assert!(a.events_of(EventKind::Fallback).is_empty(), "no step needed the fallback");
    let (worst, identical) = difference(&a, &b, "/truth");
    let (worst_tau, _) = difference(&a, &b, "/tick");
    eprintln!(
        "{name}: truth within {worst:e} of built-in {law} ({identical} of {} samples \
         bit-identical); applied torques within {worst_tau:e}",
        a.of("/truth").len()
    );
    assert!(worst <= 1e-9, "truth differs by {worst} from the built-in {law}");
    assert!(worst_tau <= 1e-9, "applied torques differ by {worst_tau}");
}

/// Another robot than Table 1, for the examples that design their gains on the run's robot.
const OTHER_ROBOT: [(&str, f64); 4] = [("m_a", 5.4), ("l", 0.58), ("j_az", 0.08), ("r_w", 0.055)];

#[test]
fn a_python_port_of_pd_eso_reproduces_the_built_in_law() {
    let _turn = serial();
    reproduces("python-pd-eso", &[python(), PD_ESO_PY], "pd-eso", &[]);
}

#[test]
fn the_examples_design_their_gains_on_the_runs_robot() {
    let _turn = serial();
    reproduces("python-pd-eso-params", &[python(), PD_ESO_PY], "pd-eso", &OTHER_ROBOT);
    let exe = rust_example();
    reproduces("rust-lqr-params", &[exe.to_str().unwrap()], "lqr-3d", &OTHER_ROBOT);
}

#[test]
fn the_rust_example_reproduces_lqr_3d() {
    let _turn = serial();
    let exe = rust_example();
    reproduces("rust-lqr", &[exe.to_str().unwrap()], "lqr-3d", &[]);
}

#[test]
fn a_plain_python_function_is_a_controller_too() {
    let _turn = serial();
    let dir = TestDir::new("python-function");
    let command = [python(), "cli/tests/python/function.py"];
    let scenario = with_exec(&dir, "function.toml", "rest_to_rest", &command);
    let out = dir.join("out");
    run_scenario(&scenario, &out, &["--duration", "2"]).assert_ok("the run with a function");
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(log.steps("/command"), (0..2000).collect::<Vec<_>>(), "it commands every step");
    assert!(log.events_of(EventKind::Fallback).is_empty());
}

#[test]
fn an_exec_controller_in_process_is_refused_before_anything_starts() {
    let dir = TestDir::new("exec-in-process");
    let scenario = with_exec(&dir, "exec.toml", "rest_to_rest", &["python3", PD_ESO_PY]);
    let out = dir.join("out");
    let refused = run_scenario(&scenario, &out, &["--in-process"]);
    assert_eq!(refused.status.code(), Some(2), "{}", refused.stderr);
    assert!(
        refused.stderr.contains("is an external process: run it without --in-process"),
        "{}",
        refused.stderr
    );
    assert!(!out.join("run.mcap").exists(), "nothing was started or written");
}

#[test]
fn live_swaps_to_a_python_controller_by_exec_and_by_attach() {
    let _turn = serial();
    let py = python();
    let dir = TestDir::new("live-own");
    let out = dir.join("out");
    let run_id = format!("own-live-{}", std::process::id());
    // Not a test of deadlines: a generous one keeps a loaded machine's hiccup (an unpinned
    // attached Python process, a cold first call) from turning a step into the fallback's.
    let scenario = scenario_variant(&dir, "live.toml", "rest_to_rest", |t| {
        set(t, "timing", "step_deadline_ms", 1000.0)
    });
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "18",
        "--realtime",
        "4",
        "--rerun",
        "save",
        "--out",
        out.to_str().unwrap(),
        "--run-id",
        &run_id,
    ]);
    live.wait_for("all components ready", Duration::from_secs(60));
    // PD-ESO has no tilt safety filter and leaves the bound in scenario 1's acceleration: it
    // is swapped in for the cruise (from about 5 s of simulated time on). The run lasts 4.5 s
    // of wall time: the four swaps below take 3 to 4 s of it on this machine.
    std::thread::sleep(Duration::from_millis(1200));
    // From a second terminal: HSMC-ESO -> the Python controller -> HSMC-ESO.
    let command = format!("{py} {PD_ESO_PY}");
    let to_python = run(&["swap", &run_id, "--exec", &command]);
    to_python.assert_ok("ballbot swap --exec");
    std::thread::sleep(Duration::from_millis(300));
    run(&["swap", &run_id, "--controller", "hsmc-eso"]).assert_ok("swap back");
    // By hand: a Python controller attaches as a standby and is swapped in by its instance id.
    let mut attached = Command::new(py)
        .args([PD_ESO_PY, "--run", &run_id])
        .current_dir(root())
        .stdin(Stdio::null())
        .spawn()
        .expect("start the attached controller");
    let instance = protocol::InstanceId::attached(attached.id()).0;
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    let standby = loop {
        let rows = ps(&run_id);
        if let Some(row) = rows.iter().find(|r| r.1 == instance) {
            break row.clone();
        }
        assert!(std::time::Instant::now() < deadline, "never attached: {rows:?}");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(standby.2, "standby", "{standby:?}");
    assert!(standby.3.contains("pd_eso.py"), "{standby:?}");
    let to_attached = run(&["swap", &run_id, "--to", &instance.to_string()]);
    to_attached.assert_ok("ballbot swap --to");
    let rows = ps(&run_id);
    assert!(rows.iter().any(|r| r.1 == instance && r.2 == "active"), "{rows:?}");
    std::thread::sleep(Duration::from_millis(300));
    run(&["swap", &run_id, "--controller", "hsmc-eso"]).assert_ok("swap back again");
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "{stderr}");
    let exit = attached.wait().expect("the attached controller ends");
    assert!(exit.success(), "a retired attached controller leaves cleanly: {exit}");

    let log = Log::read(&out.join("run.mcap"));
    let ticks = log.of("/tick");
    let commands = log.of("/command");
    let commanded = log.steps("/command");
    let missing: Vec<u64> = (0..18_000).filter(|k| commanded.binary_search(k).is_err()).collect();
    let misses = log.events_of(EventKind::DeadlineMiss);
    assert!(missing.is_empty(), "steps without a command: {missing:?}; misses: {misses:?}");
    assert_eq!(commanded.len(), 18_000, "one command per step");
    assert!(log.events_of(EventKind::Fallback).is_empty(), "no step needs the fallback");
    let mut actives = vec![ticks[0].u64("active_controller").unwrap()];
    for (t, c) in ticks.iter().zip(commands) {
        let now = t.u64("active_controller").unwrap();
        assert_eq!(c.u64("sender").unwrap(), now, "the command is the active instance's");
        if actives.last() != Some(&now) {
            actives.push(now);
        }
    }
    assert_eq!(actives, vec![100, 101, 102, instance, 103]);
    let swaps: Vec<String> = log.events_of(EventKind::Swap).into_iter().map(|e| e.3).collect();
    assert_eq!(swaps.len(), 4, "{swaps:?}");
    assert!(swaps[0].contains("pd_eso.py") && swaps[2].contains("attached"), "{swaps:?}");
    let tilt = max_tilt(&log);
    assert!(tilt < 0.1, "max tilt {tilt}");
    // The Rerun recording holds the same swaps in its event view.
    let rrd = out.join("run.rrd");
    let printed = Command::new("rerun").args(["rrd", "print", "-vvv"]).arg(&rrd).output();
    let printed = printed.expect("the rerun CLI (pip install rerun-sdk==0.36.3)");
    let text = String::from_utf8_lossy(&printed.stdout);
    for swap in &swaps {
        // "controller 100 -> 101, requested ...": the viewer's table cuts long texts.
        let head = swap.split([',', '(']).next().unwrap().trim_end();
        assert!(text.contains(head), "the Rerun event view lacks `{head}`");
    }
}

/// Runs scenario 1 for 3 s with a swap at 0.5 s to the faulty Python controller `script`;
/// returns its log and the supervisor's stderr.
fn faulty(dir: &TestDir, script: &str) -> (Log, String) {
    let path = format!("cli/tests/python/{script}");
    let scenario =
        swapping_to(dir, &format!("{script}.toml"), "rest_to_rest", 0.5, &[python(), &path]);
    let out = dir.join(script);
    let finished = run_scenario(&scenario, &out, &["--duration", "3"]);
    finished.assert_ok(&format!("the run with {script}"));
    (Log::read(&out.join("run.mcap")), finished.stderr)
}

fn texts(log: &Log, kind: EventKind) -> Vec<String> {
    log.events_of(kind).into_iter().map(|e| e.3).collect()
}

#[test]
fn faulty_python_controllers_are_handled_like_built_in_laws() {
    let _turn = serial();
    let dir = TestDir::new("faulty-python");
    let steps = (0..3000).collect::<Vec<u64>>();

    // Sleeps 0.25 s once: its steps miss the deadline and the fallback commands them.
    let (log, _) = faulty(&dir, "sleepy.py");
    assert_eq!(log.steps("/truth").len(), 3001);
    assert!(!log.events_of(EventKind::DeadlineMiss).is_empty(), "the sleep misses a deadline");
    assert!(!log.events_of(EventKind::Fallback).is_empty(), "the fallback commands those steps");

    // Raises: the step is the fallback's, the error is logged, the process is restarted.
    let (log, _) = faulty(&dir, "raises.py");
    assert_eq!(log.steps("/truth").len(), 3001);
    let faults = texts(&log, EventKind::ComponentFault);
    assert!(faults.iter().any(|t| t.contains("deliberate failure")), "{faults:?}");
    assert!(faults.iter().any(|t| t.contains("restart 1 of")), "{faults:?}");

    // NaN: refused, the fallback commands that step, the run goes on with the same process.
    let (log, _) = faulty(&dir, "nan.py");
    let refused = texts(&log, EventKind::CommandRefused);
    assert!(refused.iter().any(|t| t.contains("non-finite")), "{refused:?}");
    assert_eq!(log.events_of(EventKind::Fallback).len(), 1, "exactly the NaN step");
    assert!(log.events_of(EventKind::ComponentFault).is_empty(), "no restart for a NaN");

    // Exits mid-run: a fault, restarted as a new instance of the same command.
    let (log, _) = faulty(&dir, "exits.py");
    assert_eq!(log.steps("/truth").len(), 3001);
    let faults = texts(&log, EventKind::ComponentFault);
    assert!(faults.iter().any(|t| t.contains("exited with code 3")), "{faults:?}");

    // Another protocol version: refused with both versions, the run goes on with HSMC-ESO.
    let (log, _) = faulty(&dir, "old_protocol.py");
    let refused = texts(&log, EventKind::CommandRefused);
    let (theirs, ours) = (protocol::PROTOCOL_VERSION + 1, protocol::PROTOCOL_VERSION);
    let versions = format!("protocol version {theirs}, this run speaks version {ours}");
    assert!(refused.iter().any(|t| t.contains(&versions)), "{versions}: {refused:?}");
    assert!(log.events_of(EventKind::Swap).is_empty(), "no swap to a refused controller");
    assert_eq!(log.steps("/command"), steps, "HSMC-ESO commands every step");
    assert!(log.events_of(EventKind::Fallback).is_empty());
}

#[test]
fn two_runs_with_their_own_python_controllers_do_not_see_each_other() {
    let _turn = serial();
    let dir = TestDir::new("two-own");
    let scenario = with_exec(&dir, "py.toml", "rest_to_rest", &[python(), PD_ESO_PY]);
    let outs = [dir.join("a"), dir.join("b")];
    let children: Vec<_> = outs
        .iter()
        .map(|out| {
            ballbot()
                .args(["run", scenario.to_str().unwrap(), "--rerun", "off", "--duration", "3"])
                .arg("--out")
                .arg(out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("start a run")
        })
        .collect();
    for child in children {
        let output = child.wait_with_output().unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    }
    let [a, b] = outs.each_ref().map(|o| Log::read(&o.join("run.mcap")));
    for log in [&a, &b] {
        assert_eq!(log.steps("/command"), (0..3000).collect::<Vec<_>>());
        assert!(log.events_of(EventKind::CommandRefused).is_empty(), "no foreign command");
        assert!(log.events_of(EventKind::Fallback).is_empty());
    }
    assert_same_samples(&a, &b, "two runs side by side");
}

/// Runs scenario 1 for 2 s (one restart allowed) with `hostile.py <args>` as its controller,
/// which misbehaves from 1 s on (see the script); returns the run's exit, stderr and summary.
fn hostile(dir: &TestDir, args: &[&str]) -> (Finished, serde_json::Value) {
    let name = args.join("-");
    let mut command = vec![python(), "cli/tests/python/hostile.py"];
    command.extend(args);
    let scenario = scenario_variant(dir, &format!("{name}.toml"), "rest_to_rest", |t| {
        set(t, "controller", "exec", argv(&command));
        set(t, "timing", "max_restarts", 1);
    });
    let out = dir.join(&name);
    let finished = run_scenario(&scenario, &out, &["--duration", "2"]);
    let summary = summary(&out);
    (finished, summary)
}

/// Issue 27: each hostile answer of a Python controller is named on the terminal (stderr of
/// `ballbot run`) as it happens, with Python's own traceback for an exception; once, the run
/// completes under the fallback and a restart; in every step, the run gives up (one restart
/// allowed) and `summary.json` quotes the cause. NaN torques are refused every time, and the
/// run completes under the fallback.
#[test]
fn each_hostile_python_controller_is_named_on_the_terminal() {
    let _turn = serial();
    let dir = TestDir::new("hostile-python");
    // (hostile.py's arguments, lines on the terminal, the cause quoted when it gives up)
    let cases: [(&[&str], &[&str], Option<&str>); 7] = [
        (
            &["short", "once"],
            &[
                "fault: controller 100 failed at step 1000: ProtocolError: step() returned list of \
                 2, not 3 floats or a ballbot.Output",
                "Traceback (most recent call last):",
                "ProtocolError: step() returned list of 2, not 3 floats or a ballbot.Output: \
                 [np.float64(",
                "fault: controller 100 failed (its step returned an error) at step 1000; \
                 restart 1 of 1",
            ],
            None,
        ),
        (
            &["string"],
            &["ProtocolError: step() returned str, not 3 floats or a ballbot.Output: 'tau'"],
            Some("ProtocolError: step() returned str, not 3 floats or a ballbot.Output"),
        ),
        (
            &["none", "once"],
            &["ProtocolError: step() returned None, not 3 floats or a ballbot.Output: does it \
               end without `return`?"],
            None,
        ),
        (
            &["nan"],
            &[
                "fault: step 1000: refused a command of instance 100: non-finite torque",
                "fault: step 1002: refused a command of instance 100: non-finite torque",
                "fault: instance 100 has more faults: counted, told at the end",
                "fault: instance 100 had 1000 faults, 997 not shown (all are on /event)",
            ],
            None,
        ),
        (
            &["raises", "once"],
            &[
                "fault: controller 100 failed at step 1000: RuntimeError: boom",
                "Traceback (most recent call last):",
                "raise RuntimeError(\"boom\")",
                "ballbot: the controller failed at step 1000",
            ],
            None,
        ),
        (
            &["exits"],
            &["fault: controller 100 failed at step 1000: SystemExit: 4"],
            Some("controller 101 failed at step 1001: SystemExit: 4"),
        ),
        (
            &["hangs", "once"],
            &[
                "fault: controller 100 hung (no output for 3 deadlines) and was killed at step 100",
                // Asked for its stack before it is killed: Python says where it hung.
                "Stack (most recent call first):",
                "cli/tests/python/hostile.py\", line 49 in hangs",
            ],
            None,
        ),
    ];
    for (args, told, quoted) in cases {
        let (finished, summary) = hostile(&dir, args);
        let stderr = &finished.stderr;
        for line in told {
            assert!(stderr.contains(line), "{args:?}: `{line}` not on the terminal:\n{stderr}");
        }
        let Some(cause) = quoted else {
            // Misbehaving once, or answering NaN (refused, not a fault of the process): the
            // fallback commands those steps, the run completes.
            finished.assert_ok(&format!("{args:?}"));
            assert_eq!(summary["outcome"], "completed", "{args:?}: {summary}");
            assert_eq!(summary["steps"], 2000, "{args:?}: {summary}");
            continue;
        };
        // In every step: the restart fails alike, the run gives up quoting the cause.
        assert_eq!(finished.status.code(), Some(2), "{args:?}:\n{stderr}");
        assert_eq!(summary["outcome"], "aborted", "{args:?}: {summary}");
        let reason = summary["reason"].as_str().unwrap();
        assert!(reason.starts_with("giving up at step 1001"), "{args:?}: {reason}");
        assert!(reason.contains(cause), "{args:?}: `{cause}` not in `{reason}`");
        assert!(stderr.contains(&format!("error: {reason}")), "{args:?}:\n{stderr}");
    }
}
