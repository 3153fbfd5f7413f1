//! What each crate's dependency tree holds, by `cargo tree`: the sample types are a crate of their
//! own with no transport in it (without the `zero-copy` feature nothing is in their tree, with it
//! only iceoryx2's derive and its trait, not iceoryx2 itself); the pure lockstep layer (`sim`)
//! pulls in no IPC, recording, viewer or plotting crate, nor the supervisor any recording, viewer
//! or plotting one; and the protocol crate, what an external controller depends on, holds the bus
//! (iceoryx2) and the `controller` crate with its pure-Rust QP solver (the run's `[safety]` filter
//! runs in the controller's process, `protocol::safety`), and nothing of the supervisor, the
//! lockstep, the recording, the viewer or the plots.

use std::path::Path;
use std::process::Command;

/// The crates of `cargo tree -p <package> -e normal` with `extra` arguments.
fn tree(package: &str, extra: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let output = Command::new(env!("CARGO"))
        .args(["tree", "-p", package, "-e", "normal", "--prefix", "none", "--offline"])
        .args(extra)
        .current_dir(root)
        .output()
        .expect("run cargo tree");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8_lossy(&output.stdout);
    text.lines().filter_map(|l| l.split_whitespace().next()).map(str::to_owned).collect()
}

#[test]
fn the_sample_types_depend_on_nothing_unless_the_derive_is_asked_for() {
    assert_eq!(tree("samples", &[]), ["samples"]);
    let with = tree("samples", &["--features", "zero-copy"]);
    assert!(with.iter().any(|c| c == "iceoryx2-bb-derive-macros"), "the derive: {with:?}");
    for banned in ["iceoryx2", "iceoryx2-bb-posix", "rerun", "mcap", "plotters"] {
        assert!(!with.iter().any(|c| c == banned), "{banned} is in the tree: {with:?}");
    }
}

#[test]
fn the_lockstep_layer_has_no_ipc_recording_viewer_or_plotting_crate() {
    let crates = tree("sim", &[]);
    assert!(crates.iter().any(|c| c == "samples"), "{crates:?}");
    for banned in ["bus", "rerun", "mcap", "plotters", "libc"] {
        assert!(!crates.iter().any(|c| c == banned), "{banned} is in sim's tree");
    }
    assert!(!crates.iter().any(|c| c.starts_with("iceoryx2")), "iceoryx2 is in sim's tree");
}

#[test]
fn the_supervisor_records_and_shows_nothing_itself() {
    let crates = tree("supervisor", &[]);
    assert!(crates.iter().any(|c| c == "bus"), "{crates:?}");
    for banned in ["recording", "viz", "report", "rerun", "mcap", "plotters", "indicatif"] {
        assert!(!crates.iter().any(|c| c == banned), "{banned} is in the supervisor's tree");
    }
}

#[test]
fn the_protocol_crate_pulls_in_no_supervisor_rerun_mcap_or_plotting_crate() {
    let crates = tree("protocol", &[]);
    assert!(crates.iter().any(|c| c == "iceoryx2"), "the bus is in the tree: {crates:?}");
    assert!(
        crates.iter().any(|c| c == "controller"),
        "the safety filter is in the tree: {crates:?}"
    );
    for banned in ["supervisor", "sim", "rerun", "mcap", "plotters", "planner", "plant"] {
        assert!(!crates.iter().any(|c| c == banned), "{banned} is in the protocol's tree");
    }
}
