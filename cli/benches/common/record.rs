//! A benchmark's figures, written where the README takes them from: `docs/bench/<bench>.json`
//! with the command, the date, the commit and the machine beside the figures, which
//! `ballbot results` fills into the README's `<!--b:<bench>.NAME-->` markers (and `--check`
//! holds the README to). Shared by every benchmark the README quotes: the co-simulation ones
//! include it as `common::record`, the other crates' with
//! `#[path = "../../cli/benches/common/record.rs"] mod record;`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The figures of one benchmark run, name to text as the README quotes them.
pub struct Record {
    bench: &'static str,
    figures: Vec<(String, String)>,
}

impl Record {
    /// An empty record of the benchmark `bench` (the file's stem).
    pub fn new(bench: &'static str) -> Self {
        Self { bench, figures: Vec::new() }
    }

    /// Adds the figure `name`, as it is printed.
    pub fn figure(&mut self, name: impl Into<String>, text: impl Into<String>) {
        self.figures.push((name.into(), text.into()));
    }

    /// Writes `docs/bench/<bench>.json` and says so on stdout. `command` is how this run was
    /// started, arguments included.
    pub fn write(&self, command: &str) {
        let figures: serde_json::Map<String, serde_json::Value> =
            self.figures.iter().map(|(n, v)| (n.clone(), v.clone().into())).collect();
        let file = serde_json::json!({
            "command": command,
            "date": output_of("date", &["-u", "+%Y-%m-%dT%H:%M:%SZ"]),
            "commit": output_of("git", &["describe", "--always", "--dirty"]),
            "machine": machine(),
            "figures": figures,
        });
        let path = workspace().join("docs/bench").join(format!("{}.json", self.bench));
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_string_pretty(&file).unwrap() + "\n").unwrap();
        println!(
            "wrote {} (then `cargo run --release -- results` fills the README)",
            path.display()
        );
    }
}

/// The benchmark's command line as typed, `cargo bench -p <crate> --bench <bench> -- ARGS`.
pub fn command_line(krate: &str, bench: &str) -> String {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let tail = if args.is_empty() { String::new() } else { format!(" -- {}", args.join(" ")) };
    format!("cargo bench -p {krate} --bench {bench}{tail}")
}

/// The workspace root (every crate is one folder below it).
fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("a crate folder").to_path_buf()
}

/// The trimmed stdout of `program args` in the workspace, or `unknown`.
fn output_of(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .current_dir(workspace())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or("unknown".to_owned(), |o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
}

/// `2 x AMD EPYC ... (Linux 6.1.0), load 1.20`: the CPU model, the CPUs this process may use,
/// the kernel, and the load average over the last minute when the figures were written (what
/// else the machine ran meanwhile moves every figure).
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split(':').nth(1)))
        .map_or("unknown CPU", str::trim);
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let loadavg = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = loadavg.split_whitespace().next().unwrap_or("unknown");
    format!("{cpus} x {model} (Linux {}), load {load}", output_of("uname", &["-r"]))
}

/// The median of criterion's last run of the benchmark `id` (`group/name`), in nanoseconds,
/// from the estimates criterion saves under `target/criterion/<id>/new/`; `None` when that run
/// did not include it (a filter on the command line).
#[allow(dead_code)] // the benchmarks that are not criterion's do not call it
pub fn criterion_median_ns(id: &str) -> Option<f64> {
    let path = workspace().join("target/criterion").join(id).join("new/estimates.json");
    let estimates: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    estimates["median"]["point_estimate"].as_f64()
}
