//! Foxglove's well-known schemas in a real run's MCAP file (`/tf`, `/scene`, `/pose`, `/log`,
//! written by the recorder beside our channels), checked by readers that are not ours: the
//! PyPI `mcap` reader with Foxglove's own precompiled classes (`foxglove-schemas-protobuf`,
//! `tests/foxglove/check_foxglove.py`), Foxglove's npm reader `@mcap/core` with types generated
//! from `@foxglove/schemas` (`tests/foxglove/node/check_foxglove.mjs`), and Rerun's own MCAP
//! import (`rerun mcap convert`, then `rerun rrd print`).

mod cosim_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use bus::samples::EventKind;
use cosim_common::*;
use recording::testing::{RERUN_CLI, require_tool};
use serde_json::Value;

/// The channels in Foxglove's well-known schemas and their schemas.
const FOXGLOVE_CHANNELS: [(&str, &str); 4] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/pose", "foxglove.PosesInFrame"),
    ("/log", "foxglove.Log"),
];

/// What [`check`] needs.
const PYTHON_FOXGLOVE: &str = "python3 with the PyPI packages mcap, mcap-protobuf-support and \
    foxglove-schemas-protobuf==0.4.0 (CI installs them)";

/// Runs `scenario` as separate processes into `dir/<name>` and returns the MCAP file.
fn recorded(dir: &TestDir, scenario: &Path, name: &str) -> PathBuf {
    let out = dir.join(name);
    run_scenario(scenario, &out, &[]).assert_ok(name);
    out.join("run.mcap")
}

fn python_has_foxglove_schemas() -> bool {
    let import = "import mcap, mcap_protobuf, foxglove_schemas_protobuf";
    Command::new("python3").args(["-c", import]).output().is_ok_and(|o| o.status.success())
}

/// `program script mcap`: the JSON the checking script prints.
fn script_json(program: &str, script: &Path, mcap: &Path) -> Value {
    let output = Command::new(program).arg(script).arg(mcap).output().expect(program);
    let name = script.display();
    assert!(output.status.success(), "{name} failed:\n{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{name} prints JSON: {e}"))
}

/// `check_foxglove.py` on `mcap`.
fn check(mcap: &Path) -> Value {
    script_json("python3", &root().join("cli/tests/foxglove/check_foxglove.py"), mcap)
}

fn f64_of(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number: {}", v[key]))
}

#[test]
fn foxglove_classes_decode_every_foxglove_channel_of_a_real_run() {
    if !require_tool(PYTHON_FOXGLOVE, python_has_foxglove_schemas()) {
        return;
    }
    let dir = TestDir::new("foxglove-decode");
    let mcap = recorded(&dir, &indoor_with_a_swap(&dir, 6.0, 2.0), "run");
    let seen = check(&mcap);

    for (topic, schema) in FOXGLOVE_CHANNELS {
        assert_eq!(seen["schemas"][topic], schema, "{topic}'s schema");
    }
    // 50 Hz over 6 s, both ends included.
    for topic in ["/tf", "/pose"] {
        assert_eq!(seen["counts"][topic], 301, "{topic}: one message per 20 ms");
    }
    let frames: Vec<(String, String)> = serde_json::from_value(seen["frames"].clone()).unwrap();
    let chain = [
        ("ball", "body"),
        ("body", "wheel_1"),
        ("body", "wheel_2"),
        ("body", "wheel_3"),
        ("world", "ball"),
    ];
    let chain: Vec<_> = chain.iter().map(|(p, c)| (p.to_string(), c.to_string())).collect();
    assert_eq!(frames, chain, "world -> ball -> body -> wheels");

    // The ball frame is the ball centre: /truth's x, y at the same log time, at height r_b.
    assert_eq!(seen["ball_transforms"], 301);
    assert_eq!(f64_of(&seen, "max_ball_offset"), 0.0, "world -> ball is /truth's x, y");
    assert_eq!(f64_of(&seen, "max_pose_offset"), 0.0, "/pose is /truth's x, y");
    assert_eq!(seen["ball_heights"], serde_json::json!([seen["ball_radius"]]));
    assert!(f64_of(&seen, "ball_travel") > 0.3, "the ball moves: {}", seen["ball_travel"]);
    assert!(f64_of(&seen, "max_rotation_norm_error") < 1e-12, "unit quaternions");
    assert_eq!(seen["pose_frames"], serde_json::json!(["world"]));

    // /scene: an entity per obstacle, the robot's parts, the paths and the RRT* tree.
    let ids: Vec<String> = serde_json::from_value(seen["scene_ids"].clone()).unwrap();
    let obstacles = seen["scene_obstacles"].as_u64().unwrap();
    assert!(obstacles >= 3, "the scenario has obstacles");
    for i in 0..obstacles {
        assert!(ids.contains(&format!("obstacle/{i}")), "obstacle {i} in {ids:?}");
    }
    let others = ["ball", "body", "wheel_1", "wheel_2", "wheel_3", "path/actual"];
    for id in others.iter().chain(&["path/reference", "rrt/tree", "rrt/waypoints"]) {
        assert!(ids.contains(&id.to_string()), "{id} in {ids:?}");
    }
    assert_eq!(ids.len() as u64, obstacles + 9, "no other entities: {ids:?}");

    // /log: a line per /event, at its time, with its level.
    let events = seen["events"].as_array().unwrap();
    let logs = seen["logs"].as_array().unwrap();
    assert!(!events.is_empty(), "the swap is an /event");
    assert_eq!(logs.len(), events.len(), "a /log line per /event: {logs:?} {events:?}");
    for (event, log) in events.iter().zip(logs) {
        assert_eq!(event["time"], log["time"]);
        let text = event["text"].as_str().unwrap();
        assert!(log["message"].as_str().unwrap().ends_with(text), "{log} tells {text}");
        let level = if event["kind"] == EventKind::Swap as u64 { "INFO" } else { "WARNING" };
        assert_eq!(log["level"], level, "{log}");
    }

    // The file grows by under 10 %.
    let growth = f64_of(&seen, "foxglove_bytes") / f64_of(&seen, "other_message_bytes");
    assert!(growth < 0.10, "Foxglove channels add {:.1} % to the file", growth * 100.0);
}

/// What [`node_check`] needs.
const NODE_FOXGLOVE: &str = "node with the npm packages of cli/tests/foxglove/node \
    (`npm ci --prefix cli/tests/foxglove/node`; CI installs them)";

fn node_dir() -> PathBuf {
    root().join("cli/tests/foxglove/node")
}

fn node_has_foxglove_packages() -> bool {
    have("node", &["--version"]) && node_dir().join("node_modules/@mcap/core").is_dir()
}

/// `check_foxglove.mjs` on `mcap`.
fn node_check(mcap: &Path) -> Value {
    script_json("node", &node_dir().join("check_foxglove.mjs"), mcap)
}

#[test]
fn foxgloves_npm_reader_decodes_the_channels_with_foxglove_schema_definitions() {
    if !require_tool(NODE_FOXGLOVE, node_has_foxglove_packages()) {
        return;
    }
    let dir = TestDir::new("foxglove-npm");
    let mcap = recorded(&dir, &indoor_with_a_swap(&dir, 6.0, 2.0), "run");
    let seen = node_check(&mcap);
    assert_eq!(seen["schemas"]["/tf"], "foxglove.FrameTransforms");
    assert_eq!(seen["schemas"]["/scene"], "foxglove.SceneUpdate");
    assert_eq!(seen["counts"]["/tf"], 301);
    assert_eq!(seen["counts"]["/pose"], 301);
    let frames = serde_json::json!([
        "ball -> body",
        "body -> wheel_1",
        "body -> wheel_2",
        "body -> wheel_3",
        "world -> ball"
    ]);
    assert_eq!(seen["frames"], frames);
    assert_eq!(seen["ball_transforms"], 301);
    assert_eq!(f64_of(&seen, "max_ball_offset"), 0.0, "world -> ball is /truth's x, y");
    assert!(f64_of(&seen, "ball_travel") > 0.3, "the ball moves: {}", seen["ball_travel"]);
    let ids = seen["scene_ids"].as_array().unwrap();
    for id in ["obstacle/0", "obstacle/5", "ball", "body", "wheel_3", "path/actual", "rrt/tree"] {
        assert!(ids.contains(&Value::from(id)), "{id} in {ids:?}");
    }
    assert_eq!(seen["events"], 1, "the swap");
    let logs = seen["logs"].as_array().unwrap();
    assert_eq!(logs.len(), 1, "a /log line per /event: {logs:?}");
    assert_eq!(logs[0]["level"], "INFO");
    assert!(logs[0]["message"].as_str().unwrap().starts_with("swap (instance "), "{logs:?}");
}

#[test]
fn runs_write_bit_identical_foxglove_channels_in_and_across_processes() {
    if !require_tool(PYTHON_FOXGLOVE, python_has_foxglove_schemas()) {
        return;
    }
    let dir = TestDir::new("foxglove-determinism");
    let scenario = indoor_with_a_swap(&dir, 6.0, 2.0);
    let [a, b] = ["a", "b"].map(|name| check(&recorded(&dir, &scenario, name)));
    let out = dir.join("in-process");
    run_scenario(&scenario, &out, &["--in-process"]).assert_ok("in-process");
    let c = check(&out.join("run.mcap"));
    assert_eq!(a["counts"]["/tf"], 301);
    assert_eq!(a["counts"]["/log"], 1);
    for topic in ["/tf", "/scene", "/pose", "/log"] {
        let digest = &a["foxglove_digests"][topic];
        assert!(digest.is_string(), "{topic}: {digest}");
        assert_eq!(digest, &b["foxglove_digests"][topic], "{topic}: two runs bit for bit");
        assert_eq!(
            digest, &c["foxglove_digests"][topic],
            "{topic}: in-process as across processes"
        );
    }
}

/// The `world -> ball` rows of the `Transform3D` of entity `/tf` in `rerun rrd print -vvv`'s
/// table: their translations `[x, y, z]`, and every `(parent, child)` pair seen.
fn rerun_transforms(printed: &str) -> (Vec<[f64; 3]>, Vec<(String, String)>) {
    let mut ball = Vec::new();
    let mut pairs = Vec::new();
    for line in printed.lines() {
        let cells: Vec<&str> =
            line.split('┆').map(|c| c.trim().trim_end_matches(['│', ' '])).collect();
        // RowId, three timelines, child, parent, quaternion, translation.
        if cells.len() != 8 || !cells[4].starts_with('[') || !cells[7].starts_with("[[") {
            continue;
        }
        let name = |c: &str| c.trim_matches(['[', ']']).to_owned();
        let (child, parent) = (name(cells[4]), name(cells[5]));
        if !pairs.contains(&(parent.clone(), child.clone())) {
            pairs.push((parent.clone(), child.clone()));
        }
        if (parent.as_str(), child.as_str()) == ("world", "ball") {
            let numbers: Vec<f64> = cells[7]
                .trim_matches(['[', ']'])
                .split(',')
                .map(|v| v.trim().parse().expect("a translation component"))
                .collect();
            ball.push(numbers.try_into().expect("three components"));
        }
    }
    (ball, pairs)
}

#[test]
fn rerun_imports_the_frames_as_moving_transforms() {
    if !require_tool(RERUN_CLI, have("rerun", &["--version"])) {
        return;
    }
    let dir = TestDir::new("foxglove-rerun");
    let mcap = recorded(&dir, &indoor_with_a_swap(&dir, 6.0, 2.0), "run");
    let rrd = dir.join("imported.rrd");
    let output = Command::new("rerun")
        .args(["mcap", "convert"])
        .arg(&mcap)
        .arg("-o")
        .arg(&rrd)
        .output()
        .expect("rerun mcap convert");
    let log = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "rerun mcap convert:\n{log}");
    let printed = Command::new("rerun").args(["rrd", "print", "-vvv"]).arg(&rrd).output().unwrap();
    assert!(printed.status.success(), "{}", String::from_utf8_lossy(&printed.stderr));
    let printed = String::from_utf8_lossy(&printed.stdout);
    // Rerun's Foxglove lenses: /tf -> Transform3D, /pose -> InstancePoses3D, /log -> TextLog.
    for component in ["Transform3D:translation", "InstancePoses3D:translations", "TextLog:text"] {
        assert!(printed.contains(&format!("component: {component}")), "{component} imported");
    }

    let (ball, pairs) = rerun_transforms(&printed);
    for frame in ["body", "wheel_1", "wheel_2", "wheel_3"] {
        let parent = if frame == "body" { "ball" } else { "body" };
        assert!(pairs.contains(&(parent.to_owned(), frame.to_owned())), "{parent} -> {frame}");
    }
    assert_eq!(ball.len(), 301, "world -> ball at 50 Hz");
    let moved = ball.iter().map(|t| (t[0] - ball[0][0]).hypot(t[1] - ball[0][1]));
    let moved = moved.fold(0.0, f64::max);
    assert!(moved > 0.3, "the ball frame moves: {moved} m at most from {:?}", ball[0]);
    assert!(ball.iter().all(|t| t[2] == ball[0][2] && t[2] > 0.0), "at the ball's height");
}

#[test]
fn compare_records_the_foxglove_channels_and_the_scene_too() {
    if !require_tool(PYTHON_FOXGLOVE, python_has_foxglove_schemas()) {
        return;
    }
    let dir = TestDir::new("foxglove-compare");
    let out = dir.join("report");
    let scenario = scenario("indoor_rrt");
    let args = ["compare", scenario.to_str().unwrap(), "--controllers", "hsmc-eso,lqr-3d"];
    let extra = ["--duration", "2", "--in-process", "--out", out.to_str().unwrap()];
    run(&[&args[..], &extra[..]].concat()).assert_ok("ballbot compare");
    for law in ["hsmc-eso", "lqr-3d"] {
        let mcap = out.join(law).join("run.mcap");
        let seen = check(&mcap);
        for (topic, schema) in FOXGLOVE_CHANNELS {
            assert_eq!(seen["schemas"][topic], schema, "{law}: {topic}'s schema");
        }
        assert_eq!(seen["counts"]["/tf"], 101, "{law}: 50 Hz over 2 s, both ends");
        assert_eq!(f64_of(&seen, "max_ball_offset"), 0.0, "{law}: world -> ball is /truth's");
        assert!(seen["scene_obstacles"].as_u64().unwrap() >= 3, "{law}: the scene's obstacles");
        // The scene in the metadata lets `ballbot replay` draw the run.
        let rrd = dir.join(&format!("{law}.rrd"));
        run(&["replay", mcap.to_str().unwrap(), "--save", rrd.to_str().unwrap()])
            .assert_ok("ballbot replay of a compare run");
    }
}
