//! `ballbot model` prints a consistent model as one JSON object, and rejects bad input clearly.

use serde_json::Value;
use std::process::Command;

fn ballbot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ballbot")).args(args).output().unwrap()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect()
}

#[test]
fn prints_the_interface_keys_consistently() {
    let out = ballbot(&[
        "model",
        "--q",
        "0.1,-0.2,0.05,-0.04,0.3",
        "--dq",
        "0.2,0.1,-0.3,0.2,0.5",
        "--tau",
        "0.5,-0.2,0.1",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["M", "N", "J", "qdd", "energy", "planar", "S1", "S2", "K_lqr"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    let m = matrix(&v["M"]);
    let j = matrix(&v["J"]);
    let k = matrix(&v["K_lqr"]);
    assert_eq!(
        (m.len(), m[0].len(), j.len(), j[0].len(), k.len(), k[0].len()),
        (5, 5, 3, 5, 3, 10)
    );
    let n: Vec<f64> = v["N"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let qdd: Vec<f64> = v["qdd"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let tau = [0.5, -0.2, 0.1];
    // M q'' + N = J^T tau must hold for the printed numbers.
    for i in 0..5 {
        let lhs: f64 = (0..5).map(|c| m[i][c] * qdd[c]).sum::<f64>() + n[i];
        let rhs: f64 = (0..3).map(|r| j[r][i] * tau[r]).sum();
        assert!((lhs - rhs).abs() < 1e-9, "row {i}: {lhs} vs {rhs}");
        for c in 0..5 {
            assert!((m[i][c] - m[c][i]).abs() < 1e-12, "M not symmetric");
        }
    }
}

#[test]
fn custom_lqr_weights_change_the_gain() {
    let gain = |extra: &[&str]| {
        let mut args = vec!["model"];
        args.extend_from_slice(extra);
        let out = ballbot(&args);
        matrix(&serde_json::from_slice::<Value>(&out.stdout).unwrap()["K_lqr"])
    };
    let paper = gain(&[]);
    let heavy = gain(&["--lqr-r", "30,30,30"]);
    assert!(heavy[1][3].abs() < paper[1][3].abs(), "a larger R must lower the gain");
}

#[test]
fn bad_input_names_what_is_wrong() {
    let out = ballbot(&["model", "--q", "1,2,3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--q takes 5"));
    let dir = std::env::temp_dir().join(format!("ballbot-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, "m_b = -0.62\n").unwrap();
    let out = ballbot(&["model", "--params", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m_b") && err.contains("bad.toml"), "{err}");
}

#[test]
fn value_lists_may_start_with_a_minus() {
    // `-0.1,...` is not one number, so clap took it for the short flag `-0` unless the option
    // accepts values that start with a hyphen.
    let out = ballbot(&["model", "--q", "-0.1,0,0,0,0", "--dq", "-0.5,0,0,0,0", "--tau", "-1,0,0"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let first = |key: &str| v[key][0].as_f64().unwrap();
    assert_eq!((first("q"), first("dq"), first("tau")), (-0.1, -0.5, -1.0));
    // The `=` form has always worked and agrees.
    let eq = ballbot(&["model", "--q=-0.1,0,0,0,0", "--dq=-0.5,0,0,0,0", "--tau=-1,0,0"]);
    assert_eq!(eq.stdout, out.stdout);
    // A value that is not a number is still refused, naming the option.
    for (value, refused) in [("-x,0,0,0,0", "-x"), ("--dq", "--dq")] {
        let out = ballbot(&["model", "--q", value]);
        assert_eq!(out.status.code(), Some(2), "{value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("invalid value '{refused}' for '--q <Q>'")), "{err}");
    }
}
