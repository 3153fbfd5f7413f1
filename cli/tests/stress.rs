//! Shared-memory hygiene under stress: 200 runs back to back, each left alone, or with a
//! random component or the supervisor SIGKILLed at a random moment (seeded, see `TestRng`).
//! Every run whose supervisor was not killed completes; afterwards no process of any run is
//! left, and `/dev/shm` and iceoryx2's directory hold nothing of these runs (only this test's
//! runs are looked at, and entries of other live runs are told apart by their names: another
//! run on the machine may come and go meanwhile).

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

/// What the runs may leave behind: `/dev/shm`, iceoryx2's directory (`bus::ICEORYX2_ROOT`)
/// included.
fn shared_state() -> BTreeSet<String> {
    assert!(Path::new(bus::ICEORYX2_ROOT).starts_with("/dev/shm"));
    entries(Path::new("/dev/shm"))
}

/// A folder of iceoryx2's directory (`services`, `nodes`).
fn iceoryx2_dir(name: &str) -> std::path::PathBuf {
    Path::new(bus::ICEORYX2_ROOT).join(name)
}

/// Adds the names by which live runs whose id starts with `tag` appear in `/dev/shm` and
/// iceoryx2's directory: the ids of their nodes (a node's folder holds its name) and the ids
/// its folder tags (its ports, which name their shared memory, and its services' hashes), and
/// the unique id of each of their services (its `.service` file names the service; its
/// dynamic segment carries `unique_value << 64 | payload_value`). The doorbell pages carry the
/// run id itself.
fn note_names(tag: &str, names: &mut BTreeSet<String>) {
    let named = |file: &Path| {
        std::fs::read(file)
            .is_ok_and(|b| String::from_utf8_lossy(&b).contains(&format!("ballbot/{tag}")))
    };
    let services = std::fs::read_dir(iceoryx2_dir("services")).into_iter().flatten().flatten();
    for service in services.map(|e| e.path()).filter(|p| named(p)) {
        let Ok(text) = std::fs::read_to_string(&service) else { continue };
        let Ok(config) = text.parse::<toml::Table>() else { continue };
        let id = config.get("unique_service_id").and_then(toml::Value::as_table);
        let value = |key| id.and_then(|t| t.get(key)).and_then(toml::Value::as_integer);
        if let (Some(payload), Some(unique)) = (value("payload_value"), value("unique_value")) {
            names
                .insert((u128::from(unique as u64) << 64 | u128::from(payload as u64)).to_string());
        }
    }
    let nodes = std::fs::read_dir(iceoryx2_dir("nodes")).into_iter().flatten().flatten();
    for node in nodes.map(|e| e.path()).filter(|p| p.is_dir()) {
        let files: Vec<_> =
            std::fs::read_dir(&node).into_iter().flatten().flatten().map(|e| e.path()).collect();
        if !files.iter().any(|f| named(f)) {
            continue;
        }
        names.insert(node.file_name().unwrap().to_string_lossy().into_owned());
        for file in &files {
            let name = file.file_stem().unwrap().to_string_lossy();
            let id = name.trim_start_matches("iox2_");
            if file.extension().is_some_and(|e| e == "port_tag" || e == "service_tag") {
                names.insert(id.to_owned());
            }
        }
    }
}

/// The names of every live run but those whose id starts with `ours`, as [`note_names`]
/// notes them (the run ids from their services' names, `ballbot/<run id>/...`).
fn other_runs_names(ours: &str) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    let services = std::fs::read_dir(iceoryx2_dir("services")).into_iter().flatten().flatten();
    for service in services {
        let text = String::from_utf8_lossy(&std::fs::read(service.path()).unwrap_or_default())
            .into_owned();
        for (at, _) in text.match_indices("ballbot/") {
            let id: String = text[at + "ballbot/".len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
                .collect();
            if !id.is_empty() && !id.starts_with(ours) {
                ids.insert(id);
            }
        }
    }
    let mut names = ids.clone();
    for id in &ids {
        note_names(id, &mut names);
    }
    names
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
    let runs = format!("stress{}x", std::process::id());
    let mut names = BTreeSet::from([runs.clone()]);
    let mut rng = TestRng::seeded();
    let (mut calm, mut components, mut supervisors) = (0, 0, 0);
    for i in 0..RUNS {
        let out = dir.join(&format!("run-{i}"));
        let run_id = format!("{runs}{i}");
        let extra = ["--duration", "0.4", "--realtime", "1", "--no-mcap", "--run-id", &run_id];
        let mut live = Live::run(Path::new(&tag), &out, &extra);
        live.wait_for("all components ready", Duration::from_secs(60));
        note_names(&runs, &mut names);
        if i == 0 {
            // Entries new since `before` that neither this run nor another live run on the
            // machine (noted just before and after the look) names: what the notes miss.
            let mut others = other_runs_names(&runs);
            let now = shared_state();
            others.extend(other_runs_names(&runs));
            let unknown: Vec<_> = now
                .difference(&before)
                .filter(|e| !names.iter().chain(&others).any(|n| e.contains(n.as_str())))
                .collect();
            assert!(unknown.is_empty(), "entries of the first run not noted: {unknown:?}");
        }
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
    let ours = |entry: &&String| names.iter().any(|n| entry.contains(n.as_str()));
    let before_ours: Vec<_> = before.iter().filter(ours).collect();
    let left: Vec<_> = after.iter().filter(ours).collect();
    eprintln!(
        "{RUNS} runs: {calm} left alone, {components} with a component killed, {supervisors} \
         with the supervisor killed; {} names of theirs noted, {} entries of theirs left in \
         /dev/shm ({} entries there before, {} after, other runs' included)",
        names.len(),
        left.len(),
        before.len(),
        after.len()
    );
    assert!(names.len() > 2 * RUNS, "every run's services and nodes noted: {}", names.len());
    assert!(before_ours.is_empty(), "fresh run ids: {before_ours:?}");
    assert!(left.is_empty(), "left: {left:?}");
}
