//! `ballbot fmu export` and `ballbot fmu info` (issue 28): the exported plant FMU checked by
//! FMPy (not ours): it validates, it has every fmi3 function, FMPy's simulation equals the native
//! plant bit for bit (energy from a tilted start; the states of a recorded closed-loop run),
//! `--params` reaches the model description and the dynamics, the logger reports refusals;
//! `info` lists our FMU's and a pythonfmu3 FMU's variables; bad files get clear errors.

mod cosim_common;

use cosim_common::{Log, TestDir, ballbot, run_scenario, scenario_variant, set};
use model::Params;
use nalgebra::Vector3;
use plant::{Plant, PlantConfig};
use recording::testing::require_tool;
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const FMPY: &str = "FMPy (pip install FMPy==0.3.32)";
const PYTHONFMU3: &str = "pythonfmu3 (pip install pythonfmu3==0.3.4)";

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn helper(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu").join(name)
}

fn ok(output: Output, what: &str) -> String {
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// `ballbot fmu export [--params params] --out dir/name`.
fn export(dir: &TestDir, name: &str, params: Option<&Path>) -> PathBuf {
    let out = dir.join(name);
    let mut command = ballbot();
    command.args(["fmu", "export", "--out"]).arg(&out);
    if let Some(params) = params {
        command.arg("--params").arg(params);
    }
    let printed = ok(command.output().unwrap(), "ballbot fmu export");
    assert!(printed.contains("FMI 3.0 Co-Simulation"), "{printed}");
    out
}

/// `python3 fmpy_check.py <command> <fmu> <extra...>`, its JSON.
fn fmpy_check(command: &str, fmu: &Path, extra: &[&str]) -> Value {
    let output = Command::new("python3")
        .arg(helper("fmpy_check.py"))
        .arg(command)
        .arg(fmu)
        .args(extra)
        .output()
        .unwrap();
    serde_json::from_str(&ok(output, &format!("fmpy_check.py {command}"))).unwrap()
}

fn bits_of(value: &Value) -> Vec<u64> {
    value.as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect()
}

fn state_bits(plant: &Plant) -> Vec<u64> {
    let s = plant.state();
    s.q.iter().chain(s.dq.iter()).map(|v| v.to_bits()).collect()
}

/// FMPy's `steps`: from `start` (the initial `q`), one doStep of 1 ms per row of wheel torques.
fn fmu_steps(dir: &TestDir, fmu: &Path, q0: [f64; 5], torques: &[[f64; 3]]) -> Vec<Vec<u64>> {
    let names = ["x", "y", "phi_x", "phi_y", "phi_z"];
    let start: serde_json::Map<String, Value> =
        names.iter().zip(q0).map(|(n, v)| (n.to_string(), json!(v))).collect();
    let spec = dir.join("steps.json");
    let body = json!({"start": start, "step": 1e-3, "torques": torques});
    std::fs::write(&spec, body.to_string()).unwrap();
    let out = fmpy_check("steps", fmu, &[spec.to_str().unwrap()]);
    out["states"].as_array().unwrap().iter().map(bits_of).collect()
}

/// The native plant from `q0` under `torques`: its states after each step, as bits.
fn native_steps(params: &Params, q0: [f64; 5], torques: &[[f64; 3]]) -> Vec<Vec<u64>> {
    let config = PlantConfig { initial_q: q0, ..PlantConfig::default() };
    let mut plant = Plant::new(params, config, 1e-3).unwrap();
    torques
        .iter()
        .map(|tau| {
            plant.step_wheel_torques(&Vector3::from(*tau)).unwrap();
            state_bits(&plant)
        })
        .collect()
}

/// With FMPy installed (else skipped, or failed under `CI`): a test folder `name` and our FMU
/// exported into it as `file`.
fn exported_for_fmpy(name: &str, file: &str) -> Option<(TestDir, PathBuf)> {
    if !require_tool(FMPY, python_has("fmpy")) {
        return None;
    }
    let dir = TestDir::new(name);
    let fmu = export(&dir, file, None);
    Some((dir, fmu))
}

#[test]
fn the_exported_fmu_passes_fmpy_validate_and_has_every_fmi3_function() {
    let Some((_dir, fmu)) = exported_for_fmpy("fmu-validate", "plant.fmu") else { return };
    let validated =
        ok(Command::new("fmpy").arg("validate").arg(&fmu).output().unwrap(), "fmpy validate");
    assert!(validated.contains("No problems found"), "{validated}");
    let functions = fmpy_check("functions", &fmu, &[]);
    assert_eq!(functions["missing"], json!([]), "fmi3 functions FMPy calls that are missing");
    assert_eq!(functions["fmpy_functions"], 75, "FMPy's FMU3 knows the whole FMI 3.0 API");
}

#[test]
fn fmpy_simulating_from_a_tilted_start_conserves_energy_bit_for_bit_as_the_plant() {
    let Some((_dir, fmu)) = exported_for_fmpy("fmu-energy", "plant.fmu") else { return };
    let out = fmpy_check("energy", &fmu, &[r#"{"phi_x": 0.1, "phi_y": -0.05}"#]);
    let energy = bits_of(&out["energy"]);
    // The default experiment: 5 s, sampled every 10 ms by FMPy.
    assert_eq!(energy.len(), 501, "samples of FMPy's default experiment");
    let config = PlantConfig { initial_q: [0.0, 0.0, 0.1, -0.05, 0.0], ..PlantConfig::default() };
    let mut plant = Plant::new(&Params::default(), config, 1e-3).unwrap();
    let e0 = plant.energy();
    let mut drift = 0.0f64;
    let mut max_tilt = 0.0f64;
    for (sample, fmu_energy) in energy.iter().enumerate() {
        if sample > 0 {
            for _ in 0..10 {
                plant.step(&[0.0; 3]).unwrap();
            }
        }
        assert_eq!(*fmu_energy, plant.energy().to_bits(), "energy at sample {sample}");
        drift = drift.max(((f64::from_bits(*fmu_energy) - e0) / e0).abs());
        max_tilt = max_tilt.max(plant.state().q[2].abs()).max(plant.state().q[3].abs());
    }
    assert!(max_tilt > 1.0, "the unactuated robot falls: max tilt {max_tilt} rad");
    // The bound of plant/tests/physics.rs (RK4 at 1 ms).
    assert!(drift < 1e-7, "relative energy drift {drift:e} over 5 s");
}

#[test]
fn with_the_run_s_torques_the_fmu_steps_the_plant_process_s_states_bit_for_bit() {
    let Some((dir, fmu)) = exported_for_fmpy("fmu-truth", "plant.fmu") else { return };
    let q0 = [0.0, 0.0, 0.04, -0.03, 0.1];
    let scenario = scenario_variant(&dir, "tilted.toml", "rest_to_rest", |t| {
        set(t, "plant", "initial_q", toml::Value::try_from(q0.to_vec()).unwrap());
    });
    let out = dir.join("run");
    run_scenario(&scenario, &out, &["--duration", "1"]).assert_ok("ballbot run");
    let log = Log::read(&out.join("run.mcap"));
    let truth: Vec<_> = log.of("/truth").iter().filter(|m| m.step().unwrap() > 0).collect();
    assert_eq!(truth.len(), 1000, "one /truth per step after the start");
    let torques: Vec<[f64; 3]> = truth.iter().map(|m| m.f64s::<3>("tau").unwrap()).collect();
    assert!(torques.iter().any(|t| t.iter().any(|v| v.abs() > 0.1)), "the controller acts");
    let states = fmu_steps(&dir, &fmu, q0, &torques);
    for (k, (m, fmu_state)) in truth.iter().zip(&states).enumerate() {
        let q = m.f64s::<5>("q").unwrap();
        let dq = m.f64s::<5>("dq").unwrap();
        let process: Vec<u64> = q.iter().chain(&dq).map(|v| v.to_bits()).collect();
        assert_eq!(fmu_state, &process, "state after step {}", k + 1);
    }
}

#[test]
fn params_overrides_reach_the_model_description_and_the_dynamics() {
    let Some((dir, paper)) = exported_for_fmpy("fmu-params", "paper.fmu") else { return };
    let file = dir.join("heavy.toml");
    std::fs::write(&file, "m_a = 5.5\nl = 0.45\n").unwrap();
    let heavy = export(&dir, "heavy.fmu", Some(&file));
    let declared = fmpy_check("parameters", &heavy, &[]);
    assert_eq!(declared["m_a"]["start"], 5.5);
    assert_eq!(declared["l"]["start"], 0.45);
    assert_eq!(declared["r_b"]["start"], 0.12, "the others keep Table 1's values");
    assert_eq!(declared["m_a"]["unit"], "kg");
    assert_eq!(declared["alpha_deg"]["unit"], "deg");
    assert_eq!(declared["j_ax"]["unit"], "kg.m2");
    assert_eq!(declared.as_object().unwrap().len(), 16, "Table 1, push height, two frictions");
    let q0 = [0.0, 0.0, 0.05, 0.02, 0.0];
    let torques = vec![[0.2, -0.1, 0.05]; 200];
    let heavy_states = fmu_steps(&dir, &heavy, q0, &torques);
    let paper_states = fmu_steps(&dir, &paper, q0, &torques);
    let params = Params { m_a: 5.5, l: 0.45, ..Params::default() };
    assert_eq!(heavy_states, native_steps(&params, q0, &torques), "the heavy robot's plant");
    assert_eq!(paper_states, native_steps(&Params::default(), q0, &torques), "Table 1's plant");
    assert_ne!(heavy_states.last(), paper_states.last(), "other parameters, other motion");
}

#[test]
fn a_communication_step_off_the_internal_grid_is_an_error_the_logger_explains() {
    let Some((_dir, fmu)) = exported_for_fmpy("fmu-log", "plant.fmu") else { return };
    let out = fmpy_check("log", &fmu, &[]);
    assert_eq!(out["raised"], 3, "fmi3Error");
    let messages = out["messages"].as_array().unwrap();
    let error = messages.iter().find(|m| m[1] == "logStatusError").expect("an error logged");
    assert_eq!(error[0], 3);
    let text = error[2].as_str().unwrap();
    assert!(
        text.contains("fmi3DoStep") && text.contains("0.0015 s") && text.contains("0.001 s"),
        "{text}"
    );
    assert!(
        messages
            .iter()
            .any(|m| m[1] == "logEvents" && m[2].as_str().unwrap().contains("step mode"))
    );
    assert_eq!(out["raised_quietly"], 3, "still fmi3Error");
    assert_eq!(out["quiet"], json!([]), "logStatusError switched off: nothing logged");
    assert_eq!(out["unknown_category"], 3, "an unknown category is refused");
}

/// `ballbot fmu simulate` and FMPy's `simulate_fmu` of `fmu` with the inputs of `csv` (1 s,
/// 10 ms): the largest difference of any output at any row.
fn simulate_against_fmpy(dir: &TestDir, fmu: &Path, csv: &str) -> f64 {
    let input = dir.join("in.csv");
    std::fs::write(&input, csv).unwrap();
    let ours = dir.join("ours.csv");
    let mut command = ballbot();
    command.args(["fmu", "simulate"]).arg(fmu).args(["--step", "0.01", "--stop", "1"]);
    command.arg("--input").arg(&input).arg("--out").arg(&ours);
    let printed = ok(command.output().unwrap(), "ballbot fmu simulate");
    assert!(printed.contains("101 rows of 11 outputs"), "{printed}");
    let fmpy = fmpy_check("simulate", fmu, &[input.to_str().unwrap(), "1", "0.01"]);
    let text = std::fs::read_to_string(&ours).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 101);
    let mut worst = 0.0f64;
    for (column, name) in header.iter().enumerate() {
        let theirs = fmpy[*name].as_array().unwrap_or_else(|| panic!("FMPy has no {name}"));
        assert_eq!(theirs.len(), rows.len(), "{name}");
        for (row, value) in rows.iter().zip(theirs) {
            worst = worst.max((row[column] - value.as_f64().unwrap()).abs());
        }
    }
    worst
}

#[test]
fn fmu_simulate_gives_fmpy_s_output() {
    let Some((dir, fmu)) = exported_for_fmpy("fmu-simulate", "plant.fmu") else { return };
    let held = "time,tau_1,tau_2,tau_3\n0,0.1,0.2,-0.1\n1,0.1,0.2,-0.1\n";
    assert_eq!(simulate_against_fmpy(&dir, &fmu, held), 0.0, "constant inputs: bit for bit");
    // Between the rows both interpolate the inputs linearly, each in its own floating-point
    // order: the inputs differ in their last bits, the outputs by ~1e-14.
    let ramps = "time,tau_1,tau_2,tau_3\n0,0.1,0.2,-0.1\n0.5,0.3,-0.2,0.1\n1,0,0,0\n";
    let worst = simulate_against_fmpy(&dir, &fmu, ramps);
    assert!(worst > 0.0 && worst < 1e-12, "interpolated inputs: worst difference {worst:e}");
}

fn info(fmu: &Path) -> Output {
    ballbot().args(["fmu", "info"]).arg(fmu).output().unwrap()
}

/// The variable rows of `ballbot fmu info`: `(type, name, causality)`.
fn variable_rows(printed: &str) -> Vec<(String, String, String)> {
    printed
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.split_whitespace().collect();
            (line.starts_with("    ") && cells.len() >= 3 && cells[0] != "type")
                .then(|| (cells[0].to_owned(), cells[1].to_owned(), cells[3].to_owned()))
        })
        .collect()
}

#[test]
fn fmu_info_lists_the_variables_of_ours_and_of_a_pythonfmu3_fmu() {
    let dir = TestDir::new("fmu-info");
    let ours = export(&dir, "plant.fmu", None);
    let printed = ok(info(&ours), "ballbot fmu info");
    assert!(printed.contains("FMI 3.0 model \"ballbot plant\""), "{printed}");
    assert!(printed.contains("binaries: x86_64-linux"), "{printed}");
    assert!(printed.contains("fixedInternalStepSize=0.001"), "{printed}");
    assert!(printed.contains("hasEventMode=false"), "{printed}");
    let rows = variable_rows(&printed);
    assert_eq!(rows.len(), 34, "{printed}");
    for name in ["tau_1", "tau_2", "tau_3", "push_x"] {
        assert!(rows.contains(&("Float64".into(), name.into(), "input".into())), "{name}");
    }
    for name in
        ["x", "y", "phi_x", "phi_y", "phi_z", "dx", "dy", "dphi_x", "dphi_y", "dphi_z", "energy"]
    {
        assert!(rows.contains(&("Float64".into(), name.into(), "output".into())), "{name}");
    }
    assert!(rows.contains(&("Float64".into(), "m_a".into(), "parameter".into())));

    if !require_tool(PYTHONFMU3, python_has("pythonfmu3")) {
        return;
    }
    let built = Command::new("python3")
        .args(["-m", "pythonfmu3", "build", "-f"])
        .arg(helper("gain.py"))
        .arg("-d")
        .arg(dir.join(""))
        .output()
        .unwrap();
    ok(built, "pythonfmu3 build");
    let printed = ok(info(&dir.join("Gain.fmu")), "ballbot fmu info Gain.fmu");
    assert!(printed.contains("generationTool: PythonFMU3 0.3.4"), "{printed}");
    let rows = variable_rows(&printed);
    let expected = [("time", "independent"), ("u", "input"), ("k", "parameter"), ("y", "output")];
    let expected: Vec<_> = expected
        .iter()
        .map(|(n, c)| ("Float64".to_owned(), n.to_string(), c.to_string()))
        .collect();
    assert_eq!(rows, expected, "{printed}");
    // Its binary needs libpython in the importing process: `ballbot` loads it (see
    // cli/src/fmi_import/python.rs), then runs it as any FMU.
    let input = dir.join("gain_in.csv");
    std::fs::write(&input, "time,u\n0,1.5\n1,1.5\n").unwrap();
    let mut command = ballbot();
    command.args(["fmu", "simulate"]).arg(dir.join("Gain.fmu")).arg("--input").arg(&input);
    command.args(["--step", "0.1", "--stop", "1", "--out"]).arg(dir.join("gain.csv"));
    ok(command.output().unwrap(), "ballbot fmu simulate Gain.fmu");
    let csv = std::fs::read_to_string(dir.join("gain.csv")).unwrap();
    let y: Vec<f64> =
        csv.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
    assert_eq!(y.len(), 11, "{csv}");
    assert!(y[1..].iter().all(|&y| y == 3.0), "y = k u = 2 * 1.5 after the first step: {csv}");
}

/// A zip archive at `path` holding `files`.
fn write_zip(path: &Path, files: &[(&str, &str)]) {
    let mut archive = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, text) in files {
        archive.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
        archive.write_all(text.as_bytes()).unwrap();
    }
    archive.finish().unwrap();
}

fn refused(output: Output) -> String {
    assert_eq!(output.status.code(), Some(2), "{output:?}");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn bad_files_get_a_clear_error() {
    let dir = TestDir::new("fmu-bad");
    let missing = dir.join("missing.fmu");
    let err = refused(info(&missing));
    assert!(err.contains("cannot open") && err.contains("missing.fmu"), "{err}");

    let text = dir.join("text.fmu");
    std::fs::write(&text, "not a zip").unwrap();
    let err = refused(info(&text));
    assert!(err.contains("text.fmu is not an FMU: not a zip archive"), "{err}");

    let empty = dir.join("empty.fmu");
    write_zip(&empty, &[("readme.txt", "hello")]);
    let err = refused(info(&empty));
    assert!(err.contains("empty.fmu is not an FMU: no modelDescription.xml"), "{err}");

    let fmi2 = dir.join("fmi2.fmu");
    let description = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="old" guid="{1}">
  <CoSimulation modelIdentifier="old"/>
  <ModelVariables><ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable></ModelVariables>
  <ModelStructure/>
</fmiModelDescription>"#;
    write_zip(&fmi2, &[("modelDescription.xml", description)]);
    let err = refused(info(&fmi2));
    assert!(err.contains("fmi2.fmu is an FMI 2.0 FMU") && err.contains("FMI 3.0"), "{err}");

    let broken = dir.join("broken.fmu");
    write_zip(
        &broken,
        &[("modelDescription.xml", "<fmiModelDescription fmiVersion=\"3.0\"><a></b>")],
    );
    let err = refused(info(&broken));
    assert!(err.contains("broken.fmu: modelDescription.xml is not well-formed XML"), "{err}");

    let params = dir.join("bad.toml");
    std::fs::write(&params, "m_b = -0.62\n").unwrap();
    let out = dir.join("never.fmu");
    let err = refused(
        ballbot()
            .args(["fmu", "export", "--params"])
            .arg(&params)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(err.contains("m_b") && err.contains("bad.toml"), "{err}");
    assert!(!out.exists(), "no FMU is written from bad parameters");
    let err = refused(
        ballbot()
            .args(["fmu", "export", "--out"])
            .arg(dir.join("no/such/dir/p.fmu"))
            .output()
            .unwrap(),
    );
    assert!(err.contains("cannot create") && err.contains("p.fmu"), "{err}");
    let err = refused(
        ballbot()
            .env("BALLBOT_FMU_LIBRARY", dir.join("nowhere.so"))
            .args(["fmu", "export", "--out"])
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("BALLBOT_FMU_LIBRARY") && err.contains("nowhere.so is not a file"),
        "{err}"
    );
}
