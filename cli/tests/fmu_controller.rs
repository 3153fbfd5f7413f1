//! Issue 28, "Show": a controller FMU built with pythonfmu3 (PD-ESO in Python,
//! tests/fmu/pd_eso_fmu.py) in the lockstep follows the built-in `pd-eso` to 1e-9 on scenario 1,
//! as the run's controller (`[controller.fmu]` with parameters) and swapped into a live run
//! with `ballbot swap --fmu` or by a scripted `[[events]] fmu`; a controller FMU whose variables do not fit (an output named
//! after an input signal) is refused before start.

mod cosim_common;

use bus::samples::EventKind;
use controller::yaw::LqgYaw;
use cosim_common::*;
use recording::testing::require_tool;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const PYTHONFMU3: &str = "pythonfmu3 (pip install pythonfmu3==0.3.4)";

/// Whether pythonfmu3 is there (a CI run fails without it).
fn have_pythonfmu3() -> bool {
    let has = Command::new("python3")
        .args(["-c", "import pythonfmu3"])
        .output()
        .is_ok_and(|o| o.status.success());
    require_tool(PYTHONFMU3, has)
}

/// A helper of tests/fmu/.
fn helper(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu").join(name)
}

/// `pythonfmu3 build` of `script` into `dir`.
fn build(script: &Path, dir: &TestDir) {
    let built = Command::new("python3")
        .args(["-m", "pythonfmu3", "build", "-f"])
        .arg(script)
        .arg("-d")
        .arg(dir.join(""))
        .output()
        .unwrap();
    assert!(built.status.success(), "pythonfmu3 build: {}", String::from_utf8_lossy(&built.stderr));
}

/// Builds tests/fmu/pd_eso_fmu.py into `dir/PdEsoFmu.fmu`; `None` if pythonfmu3 is missing
/// (outside CI).
fn pd_eso_fmu(dir: &TestDir) -> Option<PathBuf> {
    if !have_pythonfmu3() {
        return None;
    }
    build(&helper("pd_eso_fmu.py"), dir);
    Some(dir.join("PdEsoFmu.fmu"))
}

/// The FMU's parameters: the yaw design of the built-in law for scenario 1's robot.
fn yaw_parameters() -> toml::Table {
    let scenario = sim::Scenario::load(&scenario("rest_to_rest")).unwrap();
    let gains = &scenario.controller.config.yaw;
    let yaw = LqgYaw::new(&scenario.params, gains, scenario.control_period_s).unwrap();
    let mut table = toml::Table::new();
    table.insert("k_yaw_1".into(), yaw.gain()[0].into());
    table.insert("k_yaw_2".into(), yaw.gain()[1].into());
    table.insert("b_yaw".into(), yaw.input_gain().into());
    table.insert("k_i".into(), gains.k_i.into());
    table
}

/// The `fmu` table of a scenario: the FMU at `path` with the yaw design as its parameters.
fn designed_fmu(path: &Path) -> toml::Table {
    let mut table = toml::Table::new();
    table.insert("path".into(), path.to_str().unwrap().into());
    table.insert("parameters".into(), yaw_parameters().into());
    table
}

/// The largest difference of any value of `topic` between two logs (same steps and senders).
fn difference(a: &Log, b: &Log, topic: &str) -> f64 {
    let (x, y) = (a.of(topic), b.of(topic));
    assert_eq!(x.len(), y.len(), "{topic}: sample count");
    let mut worst = 0.0f64;
    for (m, n) in x.iter().zip(y) {
        assert_eq!(m.step(), n.step(), "{topic}");
        for ((name, u), (_, v)) in bits(m).iter().zip(&bits(n)) {
            if ["step", "sender", "flags", "active_controller"].contains(&name.as_str()) {
                continue;
            }
            for (p, q) in u.iter().zip(v) {
                worst = worst.max((f64::from_bits(*p) - f64::from_bits(*q)).abs());
            }
        }
    }
    worst
}

/// Checks that `fmu_run` and the in-process `builtin` run agree on the truth and the applied
/// torques to 1e-9.
fn follows(fmu_run: &Log, builtin: &Log, what: &str) {
    assert!(fmu_run.events_of(EventKind::Fallback).is_empty(), "{what}: no fallback step");
    let truth = difference(fmu_run, builtin, "/truth");
    let tau = difference(fmu_run, builtin, "/tick");
    eprintln!("{what}: truth within {truth:e}, applied torques within {tau:e} of pd-eso");
    assert!(truth <= 1e-9, "{what}: truth differs by {truth} from the built-in pd-eso");
    assert!(tau <= 1e-9, "{what}: applied torques differ by {tau}");
}

#[test]
fn a_pythonfmu3_pd_eso_as_the_runs_controller_follows_the_built_in_law() {
    let _turn = serial();
    let dir = TestDir::new("fmu-controller");
    let Some(fmu) = pd_eso_fmu(&dir) else { return };
    let scenario = scenario_variant(&dir, "fmu.toml", "rest_to_rest", |t| {
        set(t, "controller", "fmu", designed_fmu(&fmu));
        set(t, "timing", "step_deadline_ms", 1000.0);
    });
    let (own, builtin) = (dir.join("own"), dir.join("builtin"));
    run_scenario(&scenario, &own, &["--duration", "4"]).assert_ok("run with the FMU controller");
    let base = scenario_variant(&dir, "builtin.toml", "rest_to_rest", |_| {});
    let extra = ["--in-process", "--controller", "pd-eso", "--duration", "4"];
    run_scenario(&base, &builtin, &extra).assert_ok("pd-eso in process");
    let (a, b) = (Log::read(&own.join("run.mcap")), Log::read(&builtin.join("run.mcap")));
    assert_eq!(a.of("/truth").len(), 4001, "every step");
    follows(&a, &b, "[controller] fmu");
}

#[test]
fn a_pythonfmu3_pd_eso_swapped_in_live_follows_the_built_in_law() {
    let _turn = serial();
    let dir = TestDir::new("fmu-controller-swap");
    let Some(fmu) = pd_eso_fmu(&dir) else { return };
    // `swap --fmu` takes the FMU alone: its parameters' defaults must be the yaw design.
    let source = std::fs::read_to_string(helper("pd_eso_fmu.py")).unwrap();
    let p = yaw_parameters();
    let defaults = format!(
        "(\"k_yaw_1\", {:?}), (\"k_yaw_2\", {:?}), (\"b_yaw\", {:?}), (\"k_i\", {:?})",
        p["k_yaw_1"].as_float().unwrap(),
        p["k_yaw_2"].as_float().unwrap(),
        p["b_yaw"].as_float().unwrap(),
        p["k_i"].as_float().unwrap()
    );
    let designed = source.replace(
        "(\"k_yaw_1\", 0.0), (\"k_yaw_2\", 0.0), (\"b_yaw\", 1.0), (\"k_i\", 30.0)",
        &defaults,
    );
    assert_ne!(designed, source, "the defaults were replaced");
    let script = dir.join("pd_eso_fmu.py");
    std::fs::write(&script, designed).unwrap();
    build(&script, &dir);

    let scenario = scenario_variant(&dir, "live.toml", "rest_to_rest", |t| {
        set(t, "timing", "step_deadline_ms", 1000.0)
    });
    let out = dir.join("out");
    let run_id = format!("fmu-swap-{}", std::process::id());
    let mut live =
        Live::run(&scenario, &out, &["--duration", "6", "--realtime", "2", "--run-id", &run_id]);
    live.wait_for("all components ready", Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(500));
    let swap = run(&["swap", &run_id, "--fmu", fmu.to_str().unwrap()]);
    swap.assert_ok("ballbot swap --fmu");
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(swaps.len(), 1, "{swaps:?}");
    let k = swaps[0].0;
    assert!(swaps[0].3.contains("(fmu /"), "{swaps:?}");
    assert!(k > 0 && k < 6000, "swapped during the run: {swaps:?}");

    follows(&log, &swapped_to_pd_eso_at(&dir, k, 6), &format!("swap --fmu at step {k}"));
}

/// The log of scenario 1 run in one process for `duration` s with a scripted swap to the
/// built-in `pd-eso` landing at step `k`.
fn swapped_to_pd_eso_at(dir: &TestDir, k: u64, duration: u32) -> Log {
    let inproc = scenario_variant(dir, "scripted.toml", "rest_to_rest", |t| {
        let mut swap = toml::Table::new();
        swap.insert("at".into(), (k as f64 * 1e-3).into());
        swap.insert("controller".into(), "pd-eso".into());
        t.insert("events".into(), toml::Value::Array(vec![toml::Value::Table(swap)]));
    });
    let builtin = dir.join("builtin");
    let extra = ["--in-process", "--duration", &duration.to_string()];
    run_scenario(&inproc, &builtin, &extra).assert_ok("in process");
    let b = Log::read(&builtin.join("run.mcap"));
    assert_eq!(b.events_of(EventKind::Swap)[0].0, k, "the scripted swap lands at step {k}");
    b
}

#[test]
fn a_scripted_swap_to_a_pythonfmu3_pd_eso_follows_the_built_in_law() {
    let _turn = serial();
    let dir = TestDir::new("fmu-controller-event");
    let Some(fmu) = pd_eso_fmu(&dir) else { return };
    let scenario = scenario_variant(&dir, "event.toml", "rest_to_rest", |t| {
        let mut swap = toml::Table::new();
        swap.insert("at".into(), 1.0.into());
        swap.insert("fmu".into(), designed_fmu(&fmu).into());
        t.insert("events".into(), toml::Value::Array(vec![toml::Value::Table(swap)]));
        set(t, "timing", "step_deadline_ms", 1000.0);
    });
    let out = dir.join("out");
    run_scenario(&scenario, &out, &["--duration", "3"]).assert_ok("[[events]] fmu");
    let log = Log::read(&out.join("run.mcap"));
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(swaps.len(), 1, "{swaps:?}");
    let k = swaps[0].0;
    assert!(swaps[0].3.contains("(fmu /"), "{swaps:?}");
    assert!((1000..3000).contains(&k), "the FMU takes over after its event at 1 s: {swaps:?}");
    follows(&log, &swapped_to_pd_eso_at(&dir, k, 3), &format!("[[events]] fmu at step {k}"));
}

#[test]
fn a_controller_fmu_whose_variables_do_not_fit_is_refused_before_start() {
    let dir = TestDir::new("fmu-controller-refused");
    if !have_pythonfmu3() {
        return;
    }
    build(&helper("gain.py"), &dir);
    let fmu = dir.join("Gain.fmu");
    let scenario = scenario_variant(&dir, "gain.toml", "rest_to_rest", |t| {
        set(t, "controller", "fmu", fmu.to_str().unwrap())
    });
    let out = dir.join("out");
    let refused = run_scenario(&scenario, &out, &[]);
    assert_eq!(refused.status.code(), Some(2), "{}", refused.stderr);
    assert!(
        refused.stderr.contains("Gain.fmu's variable `y` (for `y`) is Output, not an input"),
        "{}",
        refused.stderr
    );
    assert!(!out.join("run.mcap").exists(), "nothing was started or written");
}
