//! The protocol crate is what an external controller depends on: its dependency tree holds the
//! bus (iceoryx2) and the `controller` crate with its pure-Rust QP solver (the run's `[safety]`
//! filter runs in the controller's process, `protocol::safety`), and nothing of the supervisor,
//! the lockstep, the recording, the viewer or the plots.

use std::path::Path;
use std::process::Command;

#[test]
fn the_protocol_crate_pulls_in_no_supervisor_rerun_mcap_or_plotting_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let output = Command::new(env!("CARGO"))
        .args(["tree", "-p", "protocol", "-e", "normal", "--prefix", "none", "--offline"])
        .current_dir(root)
        .output()
        .expect("run cargo tree");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let tree = String::from_utf8_lossy(&output.stdout);
    let crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert!(crates.contains(&"iceoryx2"), "the bus is in the tree: {crates:?}");
    assert!(crates.contains(&"controller"), "the safety filter is in the tree: {crates:?}");
    for banned in ["supervisor", "sim", "rerun", "mcap", "plotters", "planner", "plant"] {
        assert!(!crates.contains(&banned), "{banned} is in the protocol's tree");
    }
}
