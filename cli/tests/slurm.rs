//! `ballbot sweep --slurm K` on a real Slurm: a one-node cluster is brought up on this machine
//! (`tests/slurm/cluster.sh` installs Debian's `slurm-wlm` and `munge` when missing and starts
//! `munged`, `slurmctld`, `slurmd`), the generated job array (4 shards) and its merge job are
//! submitted with `sbatch`, and the merged `sweep.json` equals the one a single machine writes,
//! byte for byte. The daemons are stopped afterwards, whatever the outcome.

mod cosim_common;

use cosim_common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The script that brings the cluster up and down.
fn cluster_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster.sh")
}

/// Runs `cluster.sh <action>`, returning whether it succeeded and what it printed.
fn cluster(action: &str) -> (bool, String) {
    let out = Command::new("bash").arg(cluster_script()).arg(action).output().expect("bash");
    let text =
        format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}

/// Stops the cluster when the test ends, passed or not.
struct Cluster;

impl Drop for Cluster {
    fn drop(&mut self) {
        let (ok, text) = cluster("down");
        if !ok {
            eprintln!("cluster.sh down failed:\n{text}");
        }
    }
}

/// `scontrol -o show job <id>`: one line per job (per task of an array).
fn job_states(id: &str) -> String {
    let out = Command::new("scontrol").args(["-o", "show", "job", id]).output().expect("scontrol");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of `key=` in a `scontrol -o` line.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
        .unwrap_or("")
}

/// Every Slurm log the jobs wrote into `dir`, for a failure message.
fn slurm_logs(dir: &Path) -> String {
    let mut out = String::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("slurm-") {
            let text = std::fs::read_to_string(entry.path()).unwrap_or_default();
            out += &format!("---- {name} ----\n{text}\n");
        }
    }
    out
}

#[test]
fn a_slurm_job_array_of_shards_merges_into_the_local_sweep() {
    let is_root = unsafe { libc::geteuid() } == 0;
    let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty());
    if !is_root {
        assert!(!ci, "the Slurm test starts the cluster's daemons and needs root; CI is set");
        eprintln!("\n\n*** SKIPPED: the Slurm test needs root to start a one-node cluster ***\n");
        return;
    }
    let _serial = serial();
    let (up, text) = cluster("up");
    let _cluster = Cluster;
    assert!(up, "the one-node Slurm cluster did not come up:\n{text}");

    let dir = TestDir::new("slurm");
    let sweep = |extra: &[&str]| {
        let mut a = vec!["sweep", "scenarios/rest_to_rest.toml", "--seeds", "10", "--first-seed"];
        a.extend(["3", "--controllers", "hsmc-eso,lqr-3d", "--duration", "6", "--noise"]);
        a.extend(extra);
        run(&a)
    };
    let cluster_dir = dir.join("cluster");
    let written = sweep(&["--slurm", "4", "--out", cluster_dir.to_str().unwrap()]);
    written.assert_ok("sweep --slurm 4");
    assert!(written.stdout.contains("submit with: bash"), "{}", written.stdout);
    let script = std::fs::read_to_string(cluster_dir.join("sweep.sbatch")).expect("job array");
    assert!(script.contains("#SBATCH --array=0-3"), "{script}");

    let submitted = Command::new("bash").arg(cluster_dir.join("submit.sh")).output().unwrap();
    let said = String::from_utf8_lossy(&submitted.stdout).into_owned();
    assert!(submitted.status.success(), "{said}{}", String::from_utf8_lossy(&submitted.stderr));
    // "submitted job array <id> (4 shards) and merge job <id>"
    let words: Vec<&str> = said.split_whitespace().collect();
    let (array, merge) = (words[3].to_owned(), words[words.len() - 1].to_owned());

    let deadline = Instant::now() + Duration::from_secs(600);
    loop {
        let line = job_states(&merge);
        match field(&line, "JobState") {
            "COMPLETED" => break,
            "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" => {}
            other => panic!(
                "the merge job ended {other} ({line}); the array:\n{}\n{}",
                job_states(&array),
                slurm_logs(&cluster_dir)
            ),
        }
        assert!(Instant::now() < deadline, "the jobs did not finish in 600 s:\n{line}");
        std::thread::sleep(Duration::from_millis(500));
    }
    let tasks = job_states(&array);
    let task_lines: Vec<&str> = tasks.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(task_lines.len(), 4, "four array tasks:\n{tasks}");
    for line in &task_lines {
        assert_eq!(field(line, "JobState"), "COMPLETED", "{line}");
        assert_eq!(field(line, "ExitCode"), "0:0", "{line}");
    }

    let local = dir.join("local");
    sweep(&["--out", local.to_str().unwrap()]).assert_ok("local sweep");
    let read = |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(
        read(cluster_dir.join("sweep.json")),
        read(local.join("sweep.json")),
        "the cluster's merged sweep.json is the local one\n{}",
        slurm_logs(&cluster_dir)
    );
    let status = run(&["sweep", "status", cluster_dir.to_str().unwrap()]);
    status.assert_ok("sweep status");
    assert!(status.stdout.contains("in all: 20/20 runs done in 4 folders"), "{}", status.stdout);
}
