//! Bring your own controller, measured: the step time of scenario 1 (multi-process, MCAP on)
//! with the Python port of PD-ESO and the Rust LQR example against the built-in laws they
//! port, alternating the configurations so that they share the machine's load; then the wall
//! time from `ballbot swap --exec` to the new controller commanding, for the Python and the
//! Rust controller, in a live run at real time.
//!
//! The Python controller runs under the interpreter `python3` resolves to, and once more under
//! `python3` as found on `PATH` (here a pyenv shim, which costs its own start-up).
//!
//! `cargo bench -p cli --bench own_controller [-- REPETITIONS]` (default 5; needs
//! `pip install ./python` and `cargo build --release -p lqr-example`). Prints medians and writes
//! them to `docs/bench/own_controller.json`: `builtin_pd_us`, `python_pd_us`, `python_ratio`,
//! `builtin_lqr_us`, `rust_lqr_us`, `rust_ratio`, `swap_python_ms`, `swap_path_python_ms`,
//! `swap_rust_ms`, `runs`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;

use common::record::{Record, command_line};
use common::{median, root, us_per_step};

fn ballbot() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ballbot"));
    command.current_dir(root());
    command
}

/// Scenario 1 with `[controller] exec = argv` (or the built-in `law`), written into `dir`.
fn scenario(dir: &Path, name: &str, law: &str, exec: Option<&[&str]>) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/rest_to_rest.toml")).unwrap();
    let mut table: toml::Table = toml::from_str(&text).unwrap();
    let controller = table.entry("controller").or_insert(toml::Value::Table(Default::default()));
    let controller = controller.as_table_mut().unwrap();
    controller.insert("law".into(), law.into());
    if let Some(argv) = exec {
        let argv = argv.iter().map(|s| toml::Value::from(*s)).collect();
        controller.insert("exec".into(), toml::Value::Array(argv));
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml::to_string(&table).unwrap()).unwrap();
    path
}

/// Milliseconds from each `ballbot swap --exec <command>` to the new controller commanding,
/// `count` swaps (alternating with swaps back to the built-in law) in one live run.
fn swap_times(dir: &Path, tag: &str, command: &str, count: usize) -> Vec<f64> {
    let run_id = format!("bench-swap-{tag}-{}", std::process::id());
    let mut live = ballbot()
        .args(["run", "scenarios/rest_to_rest.toml", "--rerun", "off", "--realtime", "1"])
        .args(["--duration", "25", "--run-id", &run_id, "--out"])
        .arg(dir.join("swap"))
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("start a live run");
    let mut stderr = BufReader::new(live.stderr.take().unwrap());
    let mut line = String::new();
    while !line.contains("all components ready") {
        line.clear();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the run ended before it was ready");
    }
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let mut times = Vec::new();
    for _ in 0..count {
        let swap = ballbot().args(["swap", &run_id, "--exec", command]).output().unwrap();
        assert!(swap.status.success(), "{}", String::from_utf8_lossy(&swap.stderr));
        // "controller 100 -> 101, requested at step 400: 57 steps, 28.3 ms later (...)"
        let text = String::from_utf8_lossy(&swap.stdout);
        let ms = text.split(" steps, ").nth(1).and_then(|t| t.split(' ').next()?.parse().ok());
        times.push(ms.unwrap_or_else(|| panic!("no latency in {text}")));
        let back = ballbot().args(["swap", &run_id, "--controller", "hsmc-eso"]).output().unwrap();
        assert!(back.status.success(), "{}", String::from_utf8_lossy(&back.stderr));
    }
    let _ = live.kill();
    let _ = live.wait();
    times
}

/// The interpreter `python3` runs, resolved (a `pyenv` shim in front of it is a shell script
/// that alone takes about 70 ms to start here).
fn python3() -> String {
    let out = Command::new("python3").args(["-c", "import sys; print(sys.executable)"]).output();
    String::from_utf8(out.expect("python3").stdout).unwrap().trim().to_owned()
}

fn main() {
    let repetitions = common::repetitions(5);
    let dir = std::env::temp_dir().join(format!("ballbot-bench-own-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let lqr = common::lqr_example();
    let interpreter = python3();
    let python = [interpreter.as_str(), "examples/python/pd_eso.py"];
    let configs: Vec<(&str, PathBuf)> = vec![
        ("built-in pd-eso", scenario(&dir, "pd", "pd-eso", None)),
        ("Python pd_eso.py", scenario(&dir, "py", "pd-eso", Some(&python))),
        ("built-in lqr-3d", scenario(&dir, "lqr", "lqr-3d", None)),
        ("Rust lqr-example", scenario(&dir, "rs", "lqr-3d", Some(&[lqr.as_str()]))),
    ];
    let mut times = vec![Vec::new(); configs.len()];
    for _ in 0..repetitions {
        for (i, (_, path)) in configs.iter().enumerate() {
            times[i].push(us_per_step(&[path.to_str().unwrap()], &dir.join("out")));
        }
    }
    let medians: Vec<f64> = times.iter().map(|t| median(t.clone())).collect();
    println!("scenario 1, multi-process with MCAP, {repetitions} runs each, medians:");
    for ((name, _), (m, t)) in configs.iter().zip(medians.iter().zip(&times)) {
        let all: Vec<String> = t.iter().map(|x| format!("{x:.1}")).collect();
        println!("  {name:<20} {m:7.1} us/step   [{}]", all.join(", "));
    }
    let mut record = Record::new("own_controller");
    record.figure("runs", repetitions.to_string());
    for (name, m) in
        ["builtin_pd_us", "python_pd_us", "builtin_lqr_us", "rust_lqr_us"].iter().zip(&medians)
    {
        record.figure(*name, format!("{m:.1}"));
    }
    let (python_ratio, rust_ratio) = (medians[1] / medians[0], medians[3] / medians[2]);
    println!("  Python / built-in: {python_ratio:.2}x");
    println!("  Rust example / built-in: {rust_ratio:.2}x");
    record.figure("python_ratio", format!("{python_ratio:.2}"));
    record.figure("rust_ratio", format!("{rust_ratio:.2}"));
    for (name, tag, command) in [
        ("Python", "python", python.join(" ")),
        ("Python via the python3 on PATH", "path_python", format!("python3 {}", python[1])),
        ("Rust", "rust", lqr.clone()),
    ] {
        let t = swap_times(&dir, tag, &command, repetitions);
        let all: Vec<String> = t.iter().map(|x| format!("{x:.1}")).collect();
        let ms = median(t.clone());
        println!("swap --exec request to active, {name}: median {ms:.1} ms   [{}]", all.join(", "));
        record.figure(format!("swap_{tag}_ms"), format!("{ms:.1}"));
    }
    let _ = std::fs::remove_dir_all(&dir);
    record.write(&command_line("cli", "own_controller"));
}
