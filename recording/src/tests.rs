//! Tests of the MCAP recording: wire format, round trip, truncation, backpressure, and decoding
//! by readers that are not ours (PyPI `mcap-protobuf-support`, the `rerun` CLI).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command as Process;

use samples::{Event, EventKind, Header, InstanceId, Tick};

use super::codec::{decode, encode};
use super::schema::MessageLayout;
use super::testing::{RERUN_CLI, TestDir, have, require_tool, samples_of_step};
use super::*;

fn record(path: &Path, steps: u64, config: RecorderConfig) -> (Vec<Message>, RecorderStats) {
    let mut recorder = Recorder::create(path, config).expect("create recorder");
    let mut written = Vec::new();
    for k in 0..steps {
        for sample in samples_of_step(k) {
            written.push(Message::from_sample(&sample).unwrap());
            if let Some(event) = recorder.log(sample).expect("log") {
                written.push(Message::from_sample(&event.into()).unwrap());
            }
        }
    }
    (written, recorder.finish().expect("finish"))
}

fn scenario_config() -> RecorderConfig {
    RecorderConfig {
        scenario_text: "name = \"test\"\n[plant]\ndt = 0.001\n".to_owned(),
        metadata: BTreeMap::from([("seed".to_owned(), "42".to_owned())]),
        ..Default::default()
    }
}

#[test]
fn wire_format_matches_the_protobuf_specification() {
    // Hand-encoded per https://protobuf.dev/programming-guides/encoding/: field 1 (uint64 step
    // = 300) is key 0x08 + varint AC 02; field 2 (double) key 0x11 + 8 LE bytes; field 3 (uint64
    // sender = 1) 0x18 01; field 4 (kind = 7) 0x20 07; field 5 (subject = 0) 0x28 00; field 6
    // (string "hi") key 0x32, length 2, bytes.
    let event = Event::new(
        Header { step: 300, sim_time: 0.5, sender: InstanceId(1) },
        EventKind::LogBackpressure,
        InstanceId::NONE,
        "hi",
    );
    let mut bytes = Vec::new();
    encode(&event.into(), &mut bytes);
    let mut expected = vec![0x08, 0xAC, 0x02, 0x11];
    expected.extend_from_slice(&0.5f64.to_le_bytes());
    expected.extend_from_slice(&[0x18, 0x01, 0x20, 0x07, 0x28, 0x00, 0x32, 0x02, b'h', b'i']);
    assert_eq!(bytes, expected);

    // Packed repeated double: tau_v is field 4 of Tick, key (4 << 3) | 2 = 0x22, length 24.
    let tick = Tick { header: Header::default(), tau_v: [1.0, 2.0, 3.0], ..Default::default() };
    let mut bytes = Vec::new();
    encode(&tick.into(), &mut bytes);
    let mut expected = vec![0x08, 0x00, 0x11];
    expected.extend_from_slice(&0.0f64.to_le_bytes());
    expected.extend_from_slice(&[0x18, 0x00, 0x22, 24]);
    for v in [1.0f64, 2.0, 3.0] {
        expected.extend_from_slice(&v.to_le_bytes());
    }
    expected.extend_from_slice(&[0x28, 0x00, 0x30, 0x00]);
    assert_eq!(bytes, expected);
}

#[test]
fn decoder_accepts_unpacked_repeated_and_skips_unknown_fields() {
    let layout = MessageLayout::of(Topic::Tick);
    let mut bytes = Vec::new();
    for v in [1.5f64, -2.0, 4.25] {
        bytes.push((4 << 3) | 1); // tau_v, unpacked: one 64-bit field per element
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(&[(99 << 3) as u8 | 0x80, 0x06, 0x05]); // field 99, varint 5
    bytes.extend_from_slice(&[0x28, 0x09]); // field 5 = source = 9
    let fields = decode(&layout, &bytes).expect("decode");
    let message = Message { topic: "/tick".into(), log_time_ns: 0, fields };
    assert_eq!(message.f64s::<3>("tau_v").unwrap(), [1.5, -2.0, 4.25]);
    assert_eq!(message.u64("source").unwrap(), 9);
    assert_eq!(message.u64("step").unwrap(), 0, "absent field takes its proto3 default");
    assert!(decode(&layout, &[0x08]).is_err(), "truncated varint is an error");
    assert!(decode(&layout, &[0x21, 0, 0]).is_err(), "truncated double is an error");
}

#[test]
fn schemas_parse_back_to_the_field_lists() {
    for topic in Topic::ALL {
        let layout = MessageLayout::of(topic);
        let parsed = MessageLayout::from_schema(topic.type_name(), &layout.schema_data())
            .expect("parse own schema");
        assert_eq!(parsed, layout, "{topic:?}");
        assert_eq!(&layout.fields[0].name, "step");
    }
    assert!(
        MessageLayout::from_schema("ballbot.Nope", &MessageLayout::of(Topic::Tick).schema_data())
            .is_err()
    );
    assert!(MessageLayout::from_schema("ballbot.Tick", b"\xff\xff").is_err());
}

#[test]
fn round_trip_returns_every_sample_in_order_with_metadata() {
    let dir = TestDir::new("roundtrip");
    let path = dir.join("run.mcap");
    let start = std::time::Instant::now();
    let (written, stats) = record(&path, 50, scenario_config());
    let elapsed = start.elapsed();
    assert!(stats.writer_cpu > std::time::Duration::ZERO && stats.writer_cpu <= elapsed);
    let mut reader = read_records(&path).expect("open");
    let meta = reader.run_metadata().expect("run metadata before any message").clone();
    assert_eq!(meta["scenario"], scenario_config().scenario_text);
    assert_eq!(meta["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["seed"], "42");
    let read: Vec<Message> = reader.by_ref().collect();
    assert_eq!(reader.warning(), None);
    assert_eq!(read.len(), written.len());
    for (r, w) in read.iter().zip(&written) {
        assert_eq!(r, w);
        assert_eq!(r.log_time_ns, (r.sim_time().unwrap() * 1e9).round() as u64);
    }
    let per_step = |t: Topic| stats.messages.get(&t).copied().unwrap_or(0);
    assert_eq!(per_step(Topic::Truth), 50);
    assert_eq!(per_step(Topic::Event), 5 + stats.backpressure_events);
    assert!(stats.file_bytes > 0);
}

/// A recording over an earlier run's file replaces it: the file holds the new run only, and
/// neither the old file set aside nor one a killed run left behind remains.
#[test]
fn a_recording_replaces_an_earlier_file_and_leaves_nothing_aside() {
    let dir = TestDir::new("replace");
    let path = dir.join("run.mcap");
    record(&path, 200, scenario_config());
    let killed = dir.join("run.mcap.old-1");
    std::fs::write(&killed, b"left by a killed run").unwrap();
    let (written, _) = record(&path, 20, scenario_config());
    let read: Vec<Message> = read_records(&path).expect("open").collect();
    assert_eq!(read, written, "the file is the second run's");
    let mut names: Vec<String> = std::fs::read_dir(dir.join(""))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["run.mcap"], "nothing set aside remains");
}

#[test]
fn uncompressed_chunks_hold_the_same_messages_and_bad_levels_are_refused() {
    let dir = TestDir::new("compression");
    let (zstd_path, plain_path) = (dir.join("zstd.mcap"), dir.join("plain.mcap"));
    let config = RecorderConfig { compression: ChunkCompression::Zstd(1), ..scenario_config() };
    let (written, zstd) = record(&zstd_path, 300, config);
    let (_, plain) = record(&plain_path, 300, scenario_config());
    assert_eq!(scenario_config().compression, ChunkCompression::None, "uncompressed by default");
    assert_eq!(read_records(&plain_path).unwrap().collect::<Vec<_>>(), written);
    assert_eq!(read_records(&zstd_path).unwrap().collect::<Vec<_>>(), written);
    assert!(plain.file_bytes > zstd.file_bytes, "{} <= {}", plain.file_bytes, zstd.file_bytes);
    for level in [0, 23] {
        let config =
            RecorderConfig { compression: ChunkCompression::Zstd(level), ..scenario_config() };
        let error = Recorder::create(&dir.join("bad.mcap"), config).err().expect("refused");
        assert!(error.to_string().contains(&format!("zstd level {level} ")), "{error}");
    }
}

#[test]
fn truncated_file_reads_a_prefix_up_to_the_last_complete_chunk() {
    let dir = TestDir::new("truncated");
    let path = dir.join("run.mcap");
    let config = RecorderConfig { chunk_size: 8 * 1024, ..scenario_config() };
    let (written, _) = record(&path, 2000, config);
    let bytes = std::fs::read(&path).unwrap();
    let mut previous = 0;
    for fraction in [0.3, 0.6, 0.9] {
        let cut = dir.join(&format!("cut-{fraction}.mcap"));
        std::fs::write(&cut, &bytes[..(bytes.len() as f64 * fraction) as usize]).unwrap();
        let mut reader = read_records(&cut).expect("open truncated");
        assert!(reader.run_metadata().is_some());
        let read: Vec<Message> = reader.by_ref().collect();
        let warning = reader.warning().expect("a truncated file gives a warning").to_owned();
        assert!(warning.contains("stopped after"), "{warning}");
        assert!(read.len() > previous, "more of the file gives more messages");
        assert!(read.len() < written.len());
        assert_eq!(read[..], written[..read.len()], "a prefix of what was written");
        // Each chunk holds about 8 KiB of messages; the loss is at most about one chunk.
        let expected = written.len() as f64 * fraction;
        assert!(read.len() as f64 > expected - 200.0, "{} of ~{expected}", read.len());
        previous = read.len();
    }
    let (_, warning) = read_metadata(&dir.join("cut-0.6.mcap")).unwrap();
    assert!(warning.is_some());
    assert!(matches!(read_records(&dir.join("missing.mcap")), Err(ReadError::Io { .. })));
    std::fs::write(dir.join("text.mcap"), "not mcap").unwrap();
    assert!(matches!(read_records(&dir.join("text.mcap")), Err(ReadError::NotMcap { .. })));
}

#[test]
fn full_queue_waits_counts_and_logs_backpressure_never_drops() {
    let dir = TestDir::new("backpressure");
    let path = dir.join("run.mcap");
    let config = RecorderConfig { queue_capacity: 1, sender: InstanceId(77), ..scenario_config() };
    let (written, stats) = record(&path, 3000, config);
    let read: Vec<Message> = read_records(&path).unwrap().collect();
    assert_eq!(read, written, "nothing dropped, events in place");
    let backpressure: Vec<&Message> = read
        .iter()
        .filter(|m| m.topic == samples::topic::WALL_EVENT_CHANNEL)
        .filter(|m| m.u64("kind").unwrap() == EventKind::LogBackpressure as u64)
        .collect();
    assert_eq!(backpressure.len() as u64, stats.backpressure_events);
    assert!(stats.backpressure_events > 0, "a one-slot queue fills up over 24k samples");
    assert!(backpressure.iter().all(|m| m.u64("sender").unwrap() == 77));
    assert!(backpressure[0].text("text").unwrap().starts_with("log queue full"));
    assert!(stats.backpressure_wait > std::time::Duration::ZERO);
}

#[test]
fn invalid_simulated_time_is_refused() {
    let dir = TestDir::new("badtime");
    let mut recorder = Recorder::create(&dir.join("run.mcap"), RecorderConfig::default()).unwrap();
    let bad = Tick {
        header: Header { step: 4, sim_time: f64::NAN, sender: InstanceId(1) },
        ..Default::default()
    };
    let error = recorder.log(bad).unwrap_err().to_string();
    assert!(error.contains("step 4"), "{error}");
    let negative = Tick {
        header: Header { step: 5, sim_time: -1.0, sender: InstanceId(1) },
        ..Default::default()
    };
    assert!(recorder.log(negative).is_err());
    recorder.finish().unwrap();
    assert!(Recorder::create(&dir.join("x/y/z.mcap"), RecorderConfig::default()).is_err());
}

#[test]
fn a_time_is_checked_as_loggable_exactly_when_it_rounds_to_a_nanosecond_count() {
    let rounds_to_u64 = |t: f64| {
        let ns = (t * 1e9).round();
        ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64
    };
    let edges = [
        0.0,
        -0.0,
        0.4e-9,
        -0.4e-9,
        -0.5e-9,
        -0.6e-9,
        -1.0,
        1e-3,
        25.0,
        1.8e10,
        1.8446e10,
        1.8447e10,
        1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    for t in edges {
        let header = Header { step: 1, sim_time: t, sender: InstanceId(1) };
        assert_eq!(codec::check_sim_time(&header).is_ok(), rounds_to_u64(t), "t = {t:e}");
        assert_eq!(codec::sim_time_ns(&header).is_ok(), rounds_to_u64(t), "t = {t:e}");
    }
    let both_sides = (0..2).filter(|i| rounds_to_u64([1.8446e10, 1.8447e10][*i])).count();
    assert_eq!(both_sides, 1, "the edges straddle the largest time");
}

const PY_DECODE: &str = r#"
import json, sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
out = {"counts": {}, "messages": [], "metadata": {}}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=False):
        assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
        out["counts"][channel.topic] = out["counts"].get(channel.topic, 0) + 1
        fields = {}
        for fd in proto.DESCRIPTOR.fields:
            v = getattr(proto, fd.name)
            if isinstance(v, str):
                fields[fd.name] = v
            elif isinstance(v, (int, float)):
                fields[fd.name] = repr(v)
            else:
                fields[fd.name] = [repr(x) for x in v]
        out["messages"].append({"topic": channel.topic, "log_time": message.log_time,
                                "schema": schema.name, "fields": fields})
    for m in reader.iter_metadata():
        out["metadata"][m.name] = dict(m.metadata)
print(json.dumps(out))
"#;

/// The PyPI `mcap` + `mcap-protobuf-support` packages decode every message with its schema to
/// the values we wrote.
#[test]
fn python_mcap_protobuf_decodes_every_message() {
    let tool = "python3 with the PyPI packages mcap, mcap-protobuf-support and protobuf \
                (pip install mcap mcap-protobuf-support protobuf)";
    if !python_imports("mcap, mcap_protobuf, google.protobuf", tool) {
        return;
    }
    let dir = TestDir::new("python");
    let path = dir.join("run.mcap");
    let (written, _) = record(&path, 30, scenario_config());
    let output = Process::new("python3").args(["-c", PY_DECODE]).arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let messages = json["messages"].as_array().unwrap();
    assert_eq!(messages.len(), written.len());
    for (py, ours) in messages.iter().zip(&written) {
        assert_eq!(py["topic"], ours.topic.as_str());
        assert_eq!(py["log_time"].as_u64(), Some(ours.log_time_ns));
        let channel = ours.channel().unwrap();
        assert_eq!(py["schema"], channel.type_name());
        let fields = py["fields"].as_object().unwrap();
        assert_eq!(fields.len(), ours.fields.len());
        for (name, value) in &ours.fields {
            let got = &fields[name.as_str()];
            let parse_f = |v: &serde_json::Value| v.as_str().unwrap().parse::<f64>().unwrap();
            let parse_u = |v: &serde_json::Value| v.as_str().unwrap().parse::<u64>().unwrap();
            match value {
                FieldValue::U64(v) => assert_eq!(parse_u(got), *v, "{name}"),
                FieldValue::F64(v) => assert_eq!(parse_f(got).to_bits(), v.to_bits(), "{name}"),
                FieldValue::F64s(v) => {
                    let got: Vec<f64> = got.as_array().unwrap().iter().map(parse_f).collect();
                    assert_eq!(&got, v, "{name}");
                }
                FieldValue::U64s(v) => {
                    let got: Vec<u64> = got.as_array().unwrap().iter().map(parse_u).collect();
                    assert_eq!(&got, v, "{name}");
                }
                FieldValue::Text(v) => {
                    assert_eq!(got.as_str(), Some(v.as_str()), "{name}");
                }
            }
        }
    }
    assert_eq!(json["metadata"]["ballbot"]["seed"], "42");
    assert_eq!(json["counts"]["/timing/wall"], 30);
}

/// Whether `python3` imports `modules`; when it does not, the test is skipped, or fails under
/// `CI` ([`require_tool`], naming `tool`).
fn python_imports(modules: &str, tool: &str) -> bool {
    let ok = Process::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    require_tool(tool, ok)
}

/// Reads a file with PyPI `mcap`'s `StreamReader`, CRCs validated: first its records as they
/// are in the file (the data section's CRC checked over the chunks as stored), then, if that
/// passed, every message (the chunks opened, their CRCs checked where computed). Prints the CRC
/// error if any, the chunks' and the data section's CRCs and the messages read.
const PY_VALIDATE: &str = r#"
import json, sys
from mcap.records import Chunk, DataEnd, Message
from mcap.stream_reader import CRCValidationError, StreamReader
out = {"messages": 0, "error": None, "chunk_crcs": [], "data_section_crc": None}
try:
    for record in StreamReader(sys.argv[1], emit_chunks=True, validate_crcs=True).records:
        if isinstance(record, Chunk):
            out["chunk_crcs"].append(record.uncompressed_crc)
        elif isinstance(record, DataEnd):
            out["data_section_crc"] = record.data_section_crc
    for record in StreamReader(sys.argv[1], validate_crcs=True).records:
        out["messages"] += isinstance(record, Message)
except CRCValidationError as e:
    out["error"] = str(e)
print(json.dumps(out))
"#;

/// The chunks carry no CRC of their own (0, "not computed"), but the data section's CRC covers
/// every chunk byte: PyPI `mcap` validates the file, and finds a byte changed in a chunk.
#[test]
fn the_data_section_crc_covers_the_chunks_and_a_damaged_byte_is_found() {
    if !python_imports("mcap", "python3 with the PyPI package mcap (pip install mcap)") {
        return;
    }
    let validate = |path: &Path| {
        let output = Process::new("python3").args(["-c", PY_VALIDATE]).arg(path).output().unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        serde_json::from_slice::<serde_json::Value>(&output.stdout).unwrap()
    };
    let dir = TestDir::new("data-crc");
    for compression in [ChunkCompression::None, ChunkCompression::Zstd(1)] {
        let path = dir.join("run.mcap");
        let config = RecorderConfig { chunk_size: 16 * 1024, compression, ..scenario_config() };
        let (written, _) = record(&path, 300, config);
        let good = validate(&path);
        assert_eq!(good["error"], serde_json::Value::Null, "{compression:?}: {good}");
        assert_eq!(good["messages"].as_u64(), Some(written.len() as u64));
        let chunk_crcs = good["chunk_crcs"].as_array().unwrap();
        assert!(chunk_crcs.len() > 5, "{compression:?}: several chunks: {good}");
        assert!(chunk_crcs.iter().all(|crc| crc == 0), "{compression:?}: {good}");
        assert!(good["data_section_crc"].as_u64().is_some_and(|crc| crc != 0), "{good}");

        // The last byte of a middle chunk (uncompressed: the payload of its last message): the
        // file's records still parse, and the data section's CRC tells.
        let mut bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        let chunk = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
        bytes[(chunk.chunk_start_offset + chunk.chunk_length - 1) as usize] ^= 0x10;
        let damaged = dir.join("damaged.mcap");
        std::fs::write(&damaged, &bytes).unwrap();
        let bad = validate(&damaged);
        let error = bad["error"].as_str().unwrap_or_else(|| panic!("{compression:?}: {bad}"));
        assert!(error.contains("DataEnd"), "{compression:?}: {error}");
    }
}

/// `rerun mcap info` and `rerun mcap check` accept the file, and `rerun mcap convert` turns each
/// channel into an entity carrying its protobuf message.
#[test]
fn rerun_cli_reads_the_mcap_file() {
    if !require_tool(RERUN_CLI, have("rerun")) {
        return;
    }
    let dir = TestDir::new("rerun-mcap");
    let path = dir.join("run.mcap");
    record(&path, 20, scenario_config());
    for command in ["info", "check"] {
        let output = Process::new("rerun").args(["mcap", command]).arg(&path).output().unwrap();
        let text = String::from_utf8_lossy(&output.stdout).into_owned()
            + &String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "rerun mcap {command}:\n{text}");
        if command == "info" {
            for topic in Topic::ALL {
                assert!(
                    text.contains(topic.log_channel()),
                    "info lists {}:\n{text}",
                    topic.log_channel()
                );
            }
        }
    }
    let rrd = dir.join("converted.rrd");
    let output =
        Process::new("rerun").args(["mcap", "convert"]).arg(&path).arg("-o").arg(&rrd).output();
    let output = output.unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let printed = Process::new("rerun").args(["rrd", "print", "-v"]).arg(&rrd).output().unwrap();
    let text = String::from_utf8_lossy(&printed.stdout);
    assert!(printed.status.success());
    for topic in Topic::ALL {
        let component = format!("{}:message", topic.type_name());
        assert!(text.contains(&component), "converted .rrd has {component}");
    }
}
