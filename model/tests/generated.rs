//! The committed generated equations of motion are exactly what the derivation script writes.

use std::process::Command;

#[test]
fn generated_code_is_up_to_date_with_the_derivation() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let output = Command::new("python3")
        .arg("model/derive/derive_eom.py")
        .current_dir(root)
        .output()
        .expect("python3 must be installed to check the derivation (see .ci/run)");
    assert!(
        output.status.success(),
        "derivation failed (pip install sympy==1.14.0):\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let committed = std::fs::read_to_string(format!("{root}/model/src/eom/generated.rs")).unwrap();
    assert!(
        committed == String::from_utf8_lossy(&output.stdout),
        "model/src/eom/generated.rs is stale: python3 model/derive/derive_eom.py > model/src/eom/generated.rs"
    );
}
