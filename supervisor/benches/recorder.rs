//! The MCAP writer's own cost per step, by zstd level: the samples of one in-process run of
//! scenario 1 (25 001 steps) are collected in memory, then written by a [`Recorder`] as fast as
//! it takes them, once per level. Once the queue is full the caller goes at the writer
//! thread's pace, so the time to log every sample, per step, is what the writer needs (it must
//! stay below the in-process step for the writer to keep up); finishing the file (the rest of
//! the queue, the summary, `fsync`) is reported apart, it happens after the lockstep. The level
//! the recorder uses is [`ZSTD_LEVEL`].
//!
//! `cargo bench -p supervisor --bench recorder [-- REPETITIONS]` (default 3; medians).

mod common;

use common::{median, root};
use recording::writer::ZSTD_LEVEL;
use recording::{Recorder, RecorderConfig, Sample};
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
    let repetitions: usize =
        std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(3).max(1);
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
    for level in [1, 2, 3, 6] {
        let path = dir.join(format!("level-{level}.mcap"));
        let (mut logging, mut finishing) = (Vec::new(), Vec::new());
        let mut bytes = 0;
        for _ in 0..repetitions {
            let config = RecorderConfig { zstd_level: level, ..RecorderConfig::default() };
            let mut recorder = Recorder::create(&path, config).expect("recorder");
            let start = Instant::now();
            for sample in &samples.0 {
                recorder.log(*sample).expect("log");
            }
            logging.push(start.elapsed().as_secs_f64() / steps * 1e6);
            let start = Instant::now();
            bytes = recorder.finish().expect("finish").file_bytes;
            finishing.push(start.elapsed().as_secs_f64() * 1e3);
        }
        let chosen = if level == ZSTD_LEVEL { "  (the recorder's level)" } else { "" };
        println!(
            "  zstd level {level}: {:5.2} us per step, finish {:5.1} ms, {:5.1} MB{chosen}",
            median(logging),
            median(finishing),
            bytes as f64 / 1e6
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
