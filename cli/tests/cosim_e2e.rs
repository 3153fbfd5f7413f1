//! Issue 5, "Show": scenario 1 end to end as separate processes, its MCAP file checked by
//! readers that are not ours (PyPI `mcap` + `mcap-protobuf-support`, `rerun mcap info/check`)
//! and its `.rrd` by `rerun rrd verify`.

mod cosim_common;

use bus::samples::EventKind;
use cosim_common::*;
use recording::{FieldValue, Message};
use serde_json::json;
use sim::InstanceId;
use std::process::Command;

/// Decodes every message of our channels (not the `foxglove.*` ones) in the file given as
/// argument with its stored protobuf schema and prints, per topic, the count and each message's
/// header and the bits of its first float field (JSON).
const PY_DECODE: &str = r#"
import json, struct, sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
out = {}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=False):
        assert schema.encoding == "protobuf", schema.encoding
        if schema.name.startswith("foxglove."):
            continue  # Foxglove's schemas beside ours: cli/tests/foxglove.rs
        t = out.setdefault(channel.topic, {"schema": schema.name, "rows": []})
        row = [proto.step, struct.unpack("<Q", struct.pack("<d", proto.sim_time))[0],
               proto.sender, message.log_time, message.sequence]
        for fd in proto.DESCRIPTOR.fields[3:]:
            v = getattr(proto, fd.name)
            if isinstance(v, float):
                row.append(struct.unpack("<Q", struct.pack("<d", v))[0])
            elif isinstance(v, int):
                row.append(v)
            elif isinstance(v, str):
                row.append(v)
            else:
                row.append([struct.unpack("<Q", struct.pack("<d", x))[0] if isinstance(x, float) else x for x in v])
        t["rows"].append(row)
json.dump(out, sys.stdout)
"#;

/// Our reader's decoding of a message in the same row form as [`PY_DECODE`].
fn row(m: &Message, sequence: u64) -> serde_json::Value {
    let mut row = vec![
        json!(m.step().unwrap()),
        json!(m.sim_time().unwrap().to_bits()),
        json!(m.u64("sender").unwrap()),
        json!(m.log_time_ns),
        json!(sequence),
    ];
    row.extend(m.fields.iter().skip(3).map(|(_, value)| match value {
        FieldValue::U64(v) => json!(v),
        FieldValue::F64(v) => json!(v.to_bits()),
        FieldValue::F64s(v) => json!(v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
        FieldValue::U64s(v) => json!(v),
        FieldValue::Text(v) => json!(v),
    }));
    serde_json::Value::Array(row)
}

#[test]
fn scenario_1_runs_as_processes_and_every_channel_has_one_sample_per_step() {
    let _turn = serial();
    let dir = TestDir::new("e2e");
    let out = dir.join("out");
    let scenario = scenario("rest_to_rest");
    let args = ["--duration", "3"];
    let mut all = vec!["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()];
    all.extend(["--rerun", "save"]);
    all.extend(args);
    let finished = run(&all);
    finished.assert_ok("ballbot run");
    assert!(finished.stderr.contains("run id "), "prints its run id:\n{}", finished.stderr);
    if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
        // iceoryx2 logs errors only: not its warning that it found no config file.
        let warning = "No config file was loaded";
        assert!(!finished.stderr.contains(warning), "{}", finished.stderr);
    }

    let steps = 3000u64;
    let s = summary(&out);
    assert_eq!(s["steps"], steps, "steps with a command");
    assert_eq!(s["deadline_misses"], 0);
    assert_eq!(s["faults"], 0);
    assert!(s["max_tilt_rad"].as_f64().unwrap() < 0.1, "tilt bound of scenario 1");

    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(log.warning, None, "a finished run's file is complete");
    // Every step 0..=steps has its tick, plant outputs, estimate, reference and timing; the
    // runner stops after the last step's estimate and reference (a command for step `steps`
    // would act after the end of the run), so commands cover steps 0..steps.
    let all_steps: Vec<u64> = (0..=steps).collect();
    for topic in ["/tick", "/measurement", "/truth", "/estimate", "/reference", "/timing/wall"] {
        assert_eq!(log.steps(topic), all_steps, "{topic}: one sample per step, in order");
    }
    assert_eq!(log.steps("/command"), (0..steps).collect::<Vec<_>>(), "/command");
    let senders = [
        ("/tick", InstanceId::PLANT),
        ("/measurement", InstanceId::PLANT),
        ("/truth", InstanceId::PLANT),
        ("/estimate", InstanceId::ESTIMATOR),
        ("/reference", InstanceId::PLANNER),
        ("/command", InstanceId::FIRST_CONTROLLER),
    ];
    for (topic, sender) in senders {
        for m in log.of(topic) {
            assert_eq!(m.u64("sender").unwrap(), sender.0, "{topic} step {}", m.step().unwrap());
            let k = m.step().unwrap();
            assert_eq!(m.sim_time().unwrap(), k as f64 * 1e-3, "{topic}: sim_time = k T");
            assert_eq!(m.log_time_ns, k * 1_000_000, "{topic}: log time = sim time");
        }
    }
    for t in log.of("/tick") {
        assert_eq!(t.u64("active_controller").unwrap(), InstanceId::FIRST_CONTROLLER.0);
    }
    let starts = log.events_of(EventKind::ComponentStart);
    let mut subjects: Vec<InstanceId> = starts.iter().map(|e| InstanceId(e.2)).collect();
    subjects.sort();
    assert_eq!(
        subjects,
        [
            InstanceId::PLANT,
            InstanceId::ESTIMATOR,
            InstanceId::PLANNER,
            InstanceId::FIRST_CONTROLLER
        ]
    );
    assert_eq!(log.events().len(), starts.len(), "no other events: {:?}", log.events());

    // A reader that is not ours: the PyPI `mcap` package with its protobuf decoder.
    let python = Command::new("python3").args(["-c", PY_DECODE]).arg(out.join("run.mcap")).output();
    let python =
        python.expect("python3 (CI installs: pip install mcap mcap-protobuf-support protobuf)");
    assert!(python.status.success(), "python decode: {}", String::from_utf8_lossy(&python.stderr));
    let decoded: serde_json::Value = serde_json::from_slice(&python.stdout).unwrap();
    for (topic, messages) in &log.topics {
        let theirs = &decoded[topic.as_str()];
        let rows = theirs["rows"].as_array().unwrap_or_else(|| panic!("python saw no {topic}"));
        assert_eq!(rows.len(), messages.len(), "{topic}: python count");
        let channel = messages[0].channel().unwrap();
        assert_eq!(theirs["schema"], channel.type_name(), "{topic}: schema name");
        for (i, (m, r)) in messages.iter().zip(rows).enumerate() {
            assert_eq!(&row(m, i as u64), r, "{topic} message {i}: python decodes the same bits");
        }
    }
    assert_eq!(decoded.as_object().unwrap().len(), log.topics.len(), "python sees every channel");

    // The `rerun` CLI: MCAP info and check, and the saved .rrd verifies.
    for command in ["info", "check"] {
        let output =
            Command::new("rerun").args(["mcap", command]).arg(out.join("run.mcap")).output();
        let output = output.expect("rerun CLI (CI installs: pip install rerun-sdk==0.36.3)");
        let text = String::from_utf8_lossy(&output.stdout).into_owned()
            + &String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "rerun mcap {command}:\n{text}");
        if command == "info" {
            for topic in log.topics.keys() {
                assert!(text.contains(topic.as_str()), "info lists {topic}:\n{text}");
            }
        }
    }
    let rrd = out.join("run.rrd");
    assert!(rrd.exists(), "--rerun save writes run.rrd");
    let verify = Command::new("rerun").args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify:\n{}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );
}
