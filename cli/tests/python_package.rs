//! The `ballbot` Python package's own tests (`python/tests`, pytest), run by the README's test
//! command against this build's `ballbot` binary: its model against `ballbot model`,
//! `simulate` against the built-in laws and against the same controller run as a process, the
//! examples unit-tested with constructed inputs.

mod cosim_common;

use cosim_common::*;
use std::process::Command;

/// What the suite imports (`.ci/run` installs it all).
const NEEDS: &str = "python3 with pytest, tomli-w, mcap-protobuf-support and the ballbot \
                     package (.ci/run installs them: pip install pytest==9.2.0 ... ./python)";

#[test]
fn the_python_packages_pytest_suite_passes() {
    let imports = "import ballbot, pytest, tomli_w, mcap, mcap_protobuf";
    let have = Command::new("python3").args(["-c", imports]).status().is_ok_and(|s| s.success());
    if !recording::testing::require_tool(NEEDS, have) {
        return;
    }
    let _turn = serial();
    let done = Command::new("python3")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "python/tests"])
        .current_dir(root())
        .env("BALLBOT_BIN", env!("CARGO_BIN_EXE_ballbot"))
        .output()
        .expect("run python3 -m pytest");
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&done.stdout),
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(done.status.success(), "pytest python/tests failed:\n{report}");
    assert!(report.contains(" passed"), "{report}");
}
