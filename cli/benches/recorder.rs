//! The MCAP writer's own cost per step, by chunk compression and chunk size: the samples of one
//! in-process run of scenario 1 (25 001 steps) are collected in memory, then written by a
//! [`Recorder`] as fast as it takes them, once per configuration. Once the queue is full the
//! caller goes at the writer thread's pace, so the time to log every sample, per step, is what
//! the writer needs (it must stay below the in-process step for the writer to keep up);
//! finishing the file (the rest of the queue, the summary, `fsync`) is reported apart, it
//! happens after the lockstep. The writer thread's CPU time per step is reported too: it is the
//! work done beside the lockstep of a run, less noisy than the wall time. The recorder's
//! default is marked.
//!
//! `cargo bench -p cli --bench recorder [-- REPETITIONS]` (default 3; medians, also written to
//! `docs/bench/recorder.json`: per configuration `<key>_us` per step, `<key>_cpu_us` the
//! writer's CPU per step, `<key>_finish_ms` and `<key>_mb` the file, keys such as
//! `none_256kib` (the default) and `zstd1_1mib`).

mod common;

use common::record::{Record, command_line};
use common::{median, root};
use recording::{ChunkCompression, Recorder, RecorderConfig, Sample};
use sim::Scenario;
use sim::lockstep::{SampleSink, run_in_process};
use std::time::Instant;

/// Keeps every sample of a run.
struct Collect(Vec<Sample>);

impl SampleSink for Collect {
    fn record<T: bus::Sample>(&mut self, sample: &T) {
        self.0.push(sample.to_any());
    }
}

fn main() {
    let repetitions = common::repetitions(3);
    let scenario = Scenario::load(&root().join("scenarios/rest_to_rest.toml")).expect("scenario");
    let mut samples = Collect(Vec::new());
    run_in_process(&scenario, &mut samples).expect("run");
    let steps = scenario.steps() as f64 + 1.0;
    let dir = std::env::temp_dir().join(format!("ballbot-bench-recorder-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "MCAP writer, scenario 1: {} samples ({:.1} per step), {repetitions} repetitions, medians:",
        samples.0.len(),
        samples.0.len() as f64 / steps
    );
    let configs = [
        ("zstd 1, 1 MiB chunks", ChunkCompression::Zstd(1), 1 << 20, "zstd1_1mib"),
        ("zstd 1, 256 KiB chunks", ChunkCompression::Zstd(1), 1 << 18, "zstd1_256kib"),
        ("zstd 1, 64 KiB chunks", ChunkCompression::Zstd(1), 1 << 16, "zstd1_64kib"),
        ("zstd 3, 256 KiB chunks", ChunkCompression::Zstd(3), 1 << 18, "zstd3_256kib"),
        ("none, 1 MiB chunks", ChunkCompression::None, 1 << 20, "none_1mib"),
        ("none, 256 KiB chunks", ChunkCompression::None, 1 << 18, "none_256kib"),
    ];
    // The configurations take turns, so that they share the machine's changing load.
    let mut results = vec![(Vec::new(), Vec::new(), Vec::new(), 0); configs.len()];
    for _ in 0..repetitions {
        for (i, &(_, compression, chunk_size, _)) in configs.iter().enumerate() {
            let (logging, finishing, cpu, bytes) = &mut results[i];
            let config = RecorderConfig { compression, chunk_size, ..RecorderConfig::default() };
            let mut recorder =
                Recorder::create(&dir.join(format!("config-{i}.mcap")), config).expect("recorder");
            let start = Instant::now();
            for sample in &samples.0 {
                recorder.log(sample.clone()).expect("log");
            }
            logging.push(start.elapsed().as_secs_f64() / steps * 1e6);
            let start = Instant::now();
            let stats = recorder.finish().expect("finish");
            finishing.push(start.elapsed().as_secs_f64() * 1e3);
            cpu.push(stats.writer_cpu.as_secs_f64() / steps * 1e6);
            *bytes = stats.file_bytes;
        }
    }
    let default = RecorderConfig::default();
    let mut record = Record::new("recorder");
    record.figure("runs", repetitions.to_string());
    for ((name, compression, chunk_size, key), (logging, finishing, cpu, bytes)) in
        configs.iter().zip(results)
    {
        let (logging, cpu, finishing) = (median(logging), median(cpu), median(finishing));
        record.figure(format!("{key}_us"), format!("{logging:.2}"));
        record.figure(format!("{key}_cpu_us"), format!("{cpu:.2}"));
        record.figure(format!("{key}_finish_ms"), format!("{finishing:.1}"));
        record.figure(format!("{key}_mb"), format!("{:.1}", bytes as f64 / 1e6));
        let chosen = (*compression == default.compression && *chunk_size == default.chunk_size)
            .then_some("  (the recorder's default)")
            .unwrap_or_default();
        println!(
            "  {name:<24} {logging:5.2} us per step (writer CPU {cpu:5.2}), finish {finishing:5.1} ms, \
             {:5.1} MB{chosen}",
            bytes as f64 / 1e6
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    record.write(&command_line("cli", "recorder"));
}
