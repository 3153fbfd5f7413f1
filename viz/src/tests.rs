//! Tests of the visualisation: geometry, `--rerun` parsing, and `.rrd` files checked by the
//! `rerun` CLI (verify, entity paths, live against replay).

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command as Process;

use model::Params;
use samples::{Event, EventKind, Header, PlantTruth};

use super::scene::{body_rotation, quaternion_from_z, rotate, wheels};
use super::*;
use recording::testing::{RERUN_CLI, TestDir, have, require_tool, samples_of_step};
use recording::{Recorder, RecorderConfig, Sample, read_records};

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
fn body_rotation_is_a_rotation_with_the_model_sign_conventions() {
    for (phi_x, phi_y, phi_z) in [(0.1, -0.2, 0.3), (-1.0, 0.5, 2.0), (0.0, 0.0, -3.0)] {
        let r = body_rotation(phi_x, phi_y, phi_z);
        let cols = [0, 1, 2].map(|c| [r[0][c], r[1][c], r[2][c]]);
        for i in 0..3 {
            for j in 0..3 {
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((dot(cols[i], cols[j]) - expected).abs() < 1e-12);
            }
        }
        let det = dot(
            cols[0],
            [
                cols[1][1] * cols[2][2] - cols[1][2] * cols[2][1],
                cols[1][2] * cols[2][0] - cols[1][0] * cols[2][2],
                cols[1][0] * cols[2][1] - cols[1][1] * cols[2][0],
            ],
        );
        assert!((det - 1.0).abs() < 1e-12);
    }
    // COMMON.md: phi_y > 0 leans the top to +x, phi_x > 0 leans the top to -y.
    let com = |phi_x, phi_y| rotate(&body_rotation(phi_x, phi_y, 0.0), [0.0, 0.0, 0.5]);
    assert!((com(0.0, 0.1)[0] - 0.5 * 0.1f64.sin()).abs() < 1e-12);
    assert!((com(0.1, 0.0)[1] + 0.5 * 0.1f64.sin()).abs() < 1e-12);
    // Yaw alone turns x towards y.
    let x = rotate(&body_rotation(0.0, 0.0, std::f64::consts::FRAC_PI_2), [1.0, 0.0, 0.0]);
    assert!((x[1] - 1.0).abs() < 1e-12);
}

#[test]
fn wheels_sit_on_the_ball_at_the_table_1_angles() {
    let p = Params::default();
    let ws = wheels(&p);
    for (i, w) in ws.iter().enumerate() {
        let d = dot(w.centre, w.centre).sqrt();
        assert!((d - (p.r_b + p.r_w)).abs() < 1e-12);
        let zenith = (w.centre[2] / d).acos();
        assert!((zenith - p.alpha()).abs() < 1e-12);
        let azimuth = w.centre[1].atan2(w.centre[0]).rem_euclid(std::f64::consts::TAU);
        assert!((azimuth - i as f64 * p.beta()).abs() < 1e-9, "wheel {i}: {azimuth}");
        assert!((dot(w.axle, w.axle) - 1.0).abs() < 1e-12);
        assert!(dot(w.axle, w.centre).abs() < 1e-12, "axle is perpendicular to the contact ray");
        // The quaternion turns the cylinder's z axis onto the axle.
        let [x, y, z, s] = quaternion_from_z(w.axle);
        let turned = [2.0 * (x * z + s * y), 2.0 * (y * z - s * x), 1.0 - 2.0 * (x * x + y * y)];
        for (t, a) in turned.iter().zip(w.axle) {
            assert!((t - a).abs() < 1e-12);
        }
    }
    let [x, y, z, s] = quaternion_from_z([0.0, 0.0, -1.0]);
    assert!((1.0 - 2.0 * (x * x + y * y) + 1.0).abs() < 1e-12, "{:?}", [x, y, z, s]);
}

#[test]
fn quaternion_of_a_body_rotation_turns_vectors_as_the_matrix_does() {
    for (phi_x, phi_y, phi_z) in
        [(0.1, -0.2, 0.3), (-1.0, 0.5, 2.0), (0.0, 0.0, -3.0), (3.1, 0.0, 0.0)]
    {
        let r = body_rotation(phi_x, phi_y, phi_z);
        let [x, y, z, w] = foxglove::quaternion_of(&r);
        assert!((x * x + y * y + z * z + w * w - 1.0).abs() < 1e-12);
        // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z).
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        };
        for v in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.3, -0.5, 0.8]] {
            let uv = cross([x, y, z], v);
            let uuv = cross([x, y, z], uv);
            let turned = [0, 1, 2].map(|i| v[i] + 2.0 * w * uv[i] + 2.0 * uuv[i]);
            let expected = rotate(&r, v);
            for (t, e) in turned.iter().zip(expected) {
                assert!((t - e).abs() < 1e-12, "{phi_x} {phi_y} {phi_z}: {turned:?} {expected:?}");
            }
        }
    }
}

#[test]
fn every_plotted_series_is_in_a_tab_and_every_view_shows_one() {
    if !require_tool(RERUN_CLI, have("rerun")) {
        return;
    }
    let dir = TestDir::new("viz-tabs");
    let rrd = dir.join("live.rrd");
    save_live(&rrd, &synthetic_run(200));
    let series: Vec<String> = entity_paths(&rrd)
        .into_iter()
        .filter(|p| p.starts_with("plots/") && p.matches('/').count() == 2)
        .collect();
    assert!(series.len() > 20, "{series:?}");
    let plots = || {
        layout::TABS.iter().flat_map(|tab| tab.panels()).filter_map(|panel| match panel {
            layout::Panel::Plot(name, contents) => Some((*name, *contents)),
            _ => None,
        })
    };
    for path in &series {
        assert!(plots().any(|(_, contents)| layout::shows(contents, path)), "{path} in no tab");
    }
    for (name, contents) in plots() {
        assert!(series.iter().any(|p| layout::shows(contents, p)), "view {name} shows nothing");
    }
    assert!(!layout::shows(&["plots/safety/**", "-plots/safety/flags"], "plots/safety/flags"));
    for tab in &layout::TABS {
        assert_eq!(tab.rows.len(), tab.shares.len(), "tab {}: a share per row", tab.name);
    }
    // The saved recording carries the blueprint: a container per tab, by name.
    let printed = Process::new("rerun").args(["rrd", "print", "-vvv"]).arg(&rrd).output().unwrap();
    let printed = String::from_utf8_lossy(&printed.stdout);
    for tab in &layout::TABS {
        assert!(
            printed.contains(&format!("┆ [{}]", tab.name)),
            "the blueprint has tab {}",
            tab.name
        );
    }
    // Its view properties: a legend corner per plot, the map's top-down eye, the active tab.
    let plots = plots().count();
    assert!(printed.matches("PlotLegend:corner").count() >= plots, "a legend corner per plot");
    // And a time axis per plot, from its legend's band before t = 0 to the run's end.
    assert!(printed.matches("TimeAxis:view_range").count() >= plots, "a time axis per plot");
    assert!(printed.contains("EyeControls3D:look_target"), "the map's eye");
    assert!(printed.contains("ActiveTab"), "the tab shown first");
    let names: Vec<_> = layout::TABS.iter().map(|t| t.name).collect();
    assert_eq!(
        names,
        [
            "scene",
            "tilt and barrier",
            "tracking",
            "torques and saturation",
            "observer",
            "timing and events"
        ]
    );
}

#[test]
fn rerun_mode_parses_every_form_and_rejects_the_rest() {
    assert_eq!("off".parse::<RerunMode>().unwrap(), RerunMode::Off);
    assert_eq!("auto".parse::<RerunMode>().unwrap(), RerunMode::Auto);
    assert_eq!("spawn".parse::<RerunMode>().unwrap(), RerunMode::Spawn);
    assert_eq!("save".parse::<RerunMode>().unwrap(), RerunMode::Save);
    assert_eq!(
        "connect".parse::<RerunMode>().unwrap(),
        RerunMode::Connect(mode::DEFAULT_CONNECT.to_owned())
    );
    assert_eq!(
        RerunMode::parse("connect", Some("10.0.0.2:9877")).unwrap(),
        RerunMode::Connect("rerun+http://10.0.0.2:9877/proxy".to_owned())
    );
    assert_eq!(
        "connect=rerun+http://h:1/proxy".parse::<RerunMode>().unwrap(),
        RerunMode::Connect("rerun+http://h:1/proxy".to_owned())
    );
    for bad in ["of", "connect=nohost", "connect=h:99999", ""] {
        let e = bad.parse::<RerunMode>().unwrap_err().to_string();
        assert!(e.starts_with("--rerun"), "{bad}: {e}");
    }
    assert!(RerunMode::parse("save", Some("x:1")).is_err());
}

#[test]
fn scene_validates_and_survives_the_metadata_round_trip() {
    let mut scene = Scene::new(Params::default());
    scene.tilt_bound_rad = Some(0.2);
    scene.obstacles = vec![vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]];
    scene.tree_edges = vec![[[0.0, 0.0], [0.5, 0.5]]];
    scene.waypoints = vec![[0.0, 0.0], [3.0, 3.0]];
    assert_eq!(Scene::from_metadata(&scene.to_metadata().unwrap()).unwrap(), scene);
    let mut bad = scene.clone();
    bad.obstacles.push(vec![[0.0, 0.0], [1.0, 0.0]]);
    assert!(bad.validate().unwrap_err().to_string().contains("obstacle 1 has 2 vertices"));
    let mut bad = scene.clone();
    bad.waypoints.push([f64::NAN, 0.0]);
    assert!(bad.validate().is_err());
    let mut bad = scene.clone();
    bad.tilt_bound_rad = Some(-0.1);
    assert!(bad.validate().is_err());
    let mut with_duration = scene;
    with_duration.duration_s = Some(40.0);
    let round_trip = Scene::from_metadata(&with_duration.to_metadata().unwrap()).unwrap();
    assert_eq!(round_trip, with_duration);
    with_duration.duration_s = Some(0.0);
    assert!(with_duration.validate().unwrap_err().to_string().contains("duration_s = 0"));
}

fn scene() -> Scene {
    let mut scene = Scene::new(Params::default());
    scene.tilt_bound_rad = Some(0.2);
    scene.obstacles = vec![vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]];
    scene.tree_edges = vec![[[0.0, 0.0], [0.5, 0.2]], [[0.5, 0.2], [1.0, 0.4]]];
    scene.waypoints = vec![[0.0, 0.0], [1.0, 0.4]];
    scene.duration_s = Some(0.2);
    scene
}

/// A short synthetic run: every channel per step, plus a push and some events.
fn synthetic_run(steps: u64) -> Vec<Sample> {
    let mut samples = Vec::new();
    for k in 0..steps {
        for sample in samples_of_step(k) {
            samples.push(match sample {
                Sample::Truth(t) => {
                    let tilt = 0.1 * (k as f64 * 0.05).sin();
                    Sample::Truth(PlantTruth {
                        q: [k as f64 * 1e-3, 0.5 * k as f64 * 1e-3, tilt, -tilt, 0.01 * k as f64],
                        push: if k % 50 < 5 { [10.0, 0.0, 0.0] } else { [0.0; 3] },
                        ..t
                    })
                }
                other => other,
            });
        }
    }
    let header = Header {
        step: steps - 1,
        sim_time: (steps - 1) as f64 * 1e-3,
        sender: samples::InstanceId(1),
    };
    samples.push(
        Event::new(header, EventKind::Swap, samples::InstanceId(9), "controller 3 -> 9").into(),
    );
    samples
}

fn save_live(path: &Path, samples: &[Sample]) {
    let target = RerunMode::Save.open("test", path).expect("open rrd");
    let stream = target.stream().expect("stream").clone();
    let mut sink = VizSink::new(stream, scene(), VizConfig::default()).expect("sink");
    for sample in samples {
        sink.consume_sample(sample).expect("consume");
    }
    sink.finish().expect("finish");
    drop(target);
}

/// Entity paths of an `.rrd` file, from `rerun rrd print`.
fn entity_paths(rrd: &Path) -> BTreeSet<String> {
    let out = Process::new("rerun").args(["rrd", "print"]).arg(rrd).output().expect("rrd print");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .filter_map(|w| w.strip_prefix("/"))
        .map(|w| w.trim_end_matches([',', ':', ')', ']']).to_owned())
        .filter(|w| w.starts_with("world") || w.starts_with("plots") || w == "events")
        .collect()
}

#[test]
fn saved_rrd_verifies_and_holds_every_entity() {
    if !require_tool(RERUN_CLI, have("rerun")) {
        return;
    }
    let dir = TestDir::new("viz-rrd");
    let rrd = dir.join("live.rrd");
    save_live(&rrd, &synthetic_run(200));
    let out = Process::new("rerun").args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(out.status.success(), "rerun rrd verify: {}", String::from_utf8_lossy(&out.stderr));
    let entities = entity_paths(&rrd);
    for expected in [
        "world",
        "world/ballbot",
        "world/ballbot/ball",
        "world/ballbot/body",
        "world/ballbot/body/wheels",
        "world/ballbot/push",
        "world/obstacles",
        "world/rrt/tree",
        "world/rrt/waypoints",
        "world/path",
        "world/reference_path",
        "world/reference",
        "plots/position/truth",
        "plots/position/estimate",
        "plots/tilt/bound",
        "plots/disturbance/estimate",
        "plots/disturbance/truth",
        "plots/torque/wheels",
        "plots/deadline_misses/count",
        "plots/timing/wall",
        "plots/timing/planner",
        "events",
    ] {
        assert!(entities.contains(expected), "{expected} missing from {entities:?}");
    }
}

/// The replay of a run's MCAP file (Foxglove channels included) gives the same entities and
/// data as the live stream.
#[test]
fn replay_from_mcap_matches_the_live_stream() {
    if !require_tool(RERUN_CLI, have("rerun")) {
        return;
    }
    let dir = TestDir::new("viz-replay");
    let samples = synthetic_run(300);
    let mcap = dir.join("run.mcap");
    // With the Foxglove channels beside ours, which the replay passes over.
    let foxglove = Box::new(FoxgloveView::new(scene()).unwrap());
    let mut recorder =
        Recorder::create_with_derived(&mcap, RecorderConfig::default(), Some(foxglove)).unwrap();
    let mut live = Vec::new();
    for sample in &samples {
        live.push(sample.clone());
        if let Some(event) = recorder.log(sample.clone()).unwrap() {
            live.push(event.into());
        }
    }
    recorder.finish().unwrap();
    let live_rrd = dir.join("live.rrd");
    save_live(&live_rrd, &live);

    let replay_rrd = dir.join("replay.rrd");
    let target = RerunMode::Save.open("test", &replay_rrd).unwrap();
    let mut sink =
        VizSink::new(target.stream().unwrap().clone(), scene(), VizConfig::default()).unwrap();
    let mut reader = read_records(&mcap).unwrap();
    for message in reader.by_ref() {
        sink.consume(&message).unwrap();
    }
    assert_eq!(reader.warning(), None);
    sink.finish().unwrap();
    drop(target);

    assert_eq!(entity_paths(&live_rrd), entity_paths(&replay_rrd));
    let out = Process::new("rerun")
        .args(["rrd", "compare", "--unordered"])
        .arg(&live_rrd)
        .arg(&replay_rrd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rerun rrd compare: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
