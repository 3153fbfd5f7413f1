//! The step time of a run with the plant as an FMU (`[plant] fmu`: the exported plant FMU,
//! loaded by `fmi-rs` in the plant process) against the native plant process, scenario 1
//! (1 kHz, 25 000 steps, multi-process, no MCAP so that only the plant differs), alternating
//! the two (in reverse order every other repetition) so that they share the machine's load.
//! Prints the median of each and the median of the run-by-run ratios, and writes them to
//! `docs/bench/fmu_plant.json` (`native_us`, `fmu_us`, `ratio`, `runs`).
//!
//! `cargo bench -p cli --bench fmu_plant [-- REPETITIONS]` (default 9; needs the FMU's binary
//! beside `ballbot`, which `cargo build --release` puts there). The wall time is the summary's
//! `wall_time_s`: the lockstep from the first tick to the last step, without start-up.

mod common;

use common::record::{Record, command_line};
use common::{median, root, us_per_step};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Scenario 1 with `[plant] fmu = fmu`, written into `dir`.
fn with_fmu_plant(dir: &Path, fmu: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/rest_to_rest.toml")).unwrap();
    let mut table: toml::Table = toml::from_str(&text).unwrap();
    let plant = table.entry("plant").or_insert(toml::Value::Table(Default::default()));
    plant.as_table_mut().unwrap().insert("fmu".into(), fmu.to_str().unwrap().into());
    let path = dir.join("fmu_plant.toml");
    std::fs::write(&path, toml::to_string(&table).unwrap()).unwrap();
    path
}

fn main() {
    let repetitions = common::repetitions(9);
    let dir = std::env::temp_dir().join(format!("ballbot-bench-fmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("plant.fmu");
    let exported = Command::new(env!("CARGO_BIN_EXE_ballbot"))
        .args(["fmu", "export", "--out"])
        .arg(&fmu)
        .output()
        .expect("run ballbot fmu export");
    assert!(exported.status.success(), "{}", String::from_utf8_lossy(&exported.stderr));
    let native = root().join("scenarios/rest_to_rest.toml");
    let imported = with_fmu_plant(&dir, &fmu);
    let configs = [("native plant process", native), ("FMU plant (fmi-rs)", imported)];
    let mut times = vec![Vec::new(); configs.len()];
    let out = dir.join("out");
    for repetition in 0..repetitions {
        let mut order: Vec<usize> = (0..configs.len()).collect();
        if repetition % 2 == 1 {
            order.reverse();
        }
        for i in order {
            let scenario = configs[i].1.to_str().unwrap();
            times[i].push(us_per_step(&[scenario, "--no-mcap"], &out));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("scenario 1 (rest_to_rest), 25001 steps of 1 ms, no MCAP, {repetitions} runs each:");
    for ((name, _), t) in configs.iter().zip(&times) {
        let all: Vec<String> = t.iter().map(|x| format!("{x:.1}")).collect();
        println!("  {name:<22} {:7.1} us/step  [{}]", median(t.clone()), all.join(", "));
    }
    let ratios = times[1].iter().zip(&times[0]).map(|(f, n)| f / n).collect();
    let ratio = median(ratios);
    println!("  FMU / native: {ratio:.3}x (median of the run-by-run ratios)");
    let mut record = Record::new("fmu_plant");
    record.figure("runs", repetitions.to_string());
    record.figure("native_us", format!("{:.1}", median(times[0].clone())));
    record.figure("fmu_us", format!("{:.1}", median(times[1].clone())));
    record.figure("ratio", format!("{ratio:.2}"));
    record.write(&command_line("cli", "fmu_plant"));
}
