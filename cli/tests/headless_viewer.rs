//! `ballbot run` on a machine without a display (SSH, CI) and with the `rerun` CLI installed:
//! the default `--rerun auto` must not spawn a viewer that exits at once (the stream to it would
//! never complete) but save the `.rrd` file, and the run must end with its summary.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn auto_mode_without_a_display_saves_the_recording_and_finishes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("ballbot-headless-{}", std::process::id()));
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_ballbot"))
        .current_dir(&root)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["run", "scenarios/balance.toml", "--in-process", "--duration", "0.5", "--out"])
        .arg(&out)
        .output()
        .expect("run ballbot");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(30), "took {:?}", started.elapsed());
    assert!(out.join("summary.json").exists(), "summary written");
    assert!(out.join("run.rrd").exists(), "the recording is saved, not streamed: {stderr}");
    assert!(!stderr.contains("did not complete"), "{stderr}");
    let _ = std::fs::remove_dir_all(&out);
}
