//! Shared-memory hygiene under stress: 200 runs back to back, each left alone, or with a
//! random component or the supervisor SIGKILLed at a random moment (seeded, see `TestRng`).
//! Every run whose supervisor was not killed completes; afterwards no process of any run is
//! left, and `/dev/shm` and iceoryx2's directory hold what they held before.

mod cosim_common;

use cosim_common::*;
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

/// Runs in the test.
const RUNS: usize = 200;

/// The entries below `dir` (recursively), as paths.
fn entries(dir: &Path) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let path = entry.path();
            if path.is_dir() {
                todo.push(path.clone());
            }
            found.insert(path.display().to_string());
        }
    }
    found
}

/// What the runs may leave behind: `/dev/shm` and iceoryx2's directory.
fn shared_state() -> BTreeSet<String> {
    let mut all = entries(Path::new("/dev/shm"));
    all.extend(entries(Path::new("/tmp/iceoryx2")));
    all
}

/// Processes of the runs of this test (their command line names its scenario folder).
fn leftovers(tag: &str) -> Vec<(u32, String)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if cmdline.contains(tag) && alive(pid) {
            found.push((pid, cmdline));
        }
    }
    found
}

#[test]
fn two_hundred_runs_with_random_kills_leave_nothing_behind() {
    let _turn = serial();
    let dir = TestDir::new("stress");
    // The components load the scenario by path: a copy in this test's folder tags them.
    let scenario = dir.join("stress.toml");
    std::fs::copy(self::scenario("rest_to_rest"), &scenario).unwrap();
    let tag = scenario.to_str().unwrap().to_owned();
    // A first run cleans what earlier tests may have left; then the state to come back to.
    run_scenario(&scenario, &dir.join("first"), &["--duration", "0.1"]).assert_ok("first run");
    let before = shared_state();
    let mut rng = TestRng::seeded();
    let (mut calm, mut components, mut supervisors) = (0, 0, 0);
    for i in 0..RUNS {
        let out = dir.join(&format!("run-{i}"));
        let mut live = Live::start(&[
            "run",
            &tag,
            "--duration",
            "0.4",
            "--realtime",
            "1",
            "--rerun",
            "off",
            "--no-mcap",
            "--out",
            out.to_str().unwrap(),
        ]);
        live.wait_for("all components ready", Duration::from_secs(60));
        let draw = rng.unit();
        std::thread::sleep(Duration::from_secs_f64(0.35 * rng.unit()));
        let supervisor = live.child.id();
        if draw < 0.5 {
            calm += 1;
        } else if draw < 0.8 {
            components += 1;
            let role = ["plant", "estimator", "planner", "controller"][(rng.unit() * 4.0) as usize];
            if let [pid] = nodes(supervisor, role)[..] {
                signal(pid, "KILL");
            }
        } else {
            supervisors += 1;
            signal(supervisor, "KILL");
            let _ = live.finish(Duration::from_secs(10));
            continue;
        }
        let (status, stderr) = live.finish(Duration::from_secs(60));
        assert!(status.success(), "run {i} did not complete:\n{stderr}");
        let s = summary(&out);
        assert_eq!(s["steps"], 400, "run {i} ran every step");
    }
    // Components of killed supervisors leave within their liveness period; the next run's
    // clean-up removes what they left.
    let end = std::time::Instant::now() + Duration::from_secs(10);
    while !leftovers(&tag).is_empty() && std::time::Instant::now() < end {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(leftovers(&tag).is_empty(), "processes left: {:?}", leftovers(&tag));
    run_scenario(&scenario, &dir.join("last"), &["--duration", "0.1"]).assert_ok("last run");
    let after = shared_state();
    let added: Vec<_> = after.difference(&before).collect();
    let removed: Vec<_> = before.difference(&after).collect();
    eprintln!(
        "{RUNS} runs: {calm} left alone, {components} with a component killed, {supervisors} \
         with the supervisor killed; {} entries in /dev/shm and /tmp/iceoryx2 before and after",
        before.len()
    );
    assert!(added.is_empty() && removed.is_empty(), "left: {added:?}; gone: {removed:?}");
}
