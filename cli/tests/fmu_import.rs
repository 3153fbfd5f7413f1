//! Issue 28, import: an FMI 3.0 Co-Simulation FMU as the plant of the lockstep (`[plant] fmu`).
//! The exported plant FMU as the plant gives the native plant process's samples bit for bit;
//! FMUs the lockstep cannot step are refused before any process starts, naming the FMU and
//! the cause; a pythonfmu3 FMU that fails or crashes inside fmi3DoStep is a plant fault under
//! the scenario's policy (restarts, then giving up), told with the FMU's name, and no process
//! of the run is left behind.

mod cosim_common;

use cosim_common::{
    Log, TestDir, assert_same_physics, ballbot, run_scenario, scenario_variant, set,
};
use recording::testing::require_tool;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;

const PYTHONFMU3: &str = "pythonfmu3 (pip install pythonfmu3==0.3.4)";

/// `ballbot fmu export --out dir/plant.fmu`.
fn export(dir: &TestDir) -> PathBuf {
    let out = dir.join("plant.fmu");
    let done = ballbot().args(["fmu", "export", "--out"]).arg(&out).output().unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    out
}

/// Scenario rest_to_rest, 1.5 s, from a tilted start, its `[plant]` edited by `plant`.
fn tilted(dir: &TestDir, file: &str, plant: impl FnOnce(&mut toml::Table)) -> PathBuf {
    scenario_variant(dir, file, "rest_to_rest", |t| {
        t.insert("duration_s".to_owned(), 1.5.into());
        set(t, "timing", "max_restarts", 1);
        set(t, "plant", "initial_q", toml::Value::try_from([0.0, 0.0, 0.03, -0.02, 0.0]).unwrap());
        plant(t["plant"].as_table_mut().unwrap());
    })
}

#[test]
fn the_exported_plant_fmu_as_the_plant_gives_the_native_plant_s_run_bit_for_bit() {
    let dir = TestDir::new("fmu-plant");
    let fmu = export(&dir);
    let native = tilted(&dir, "native.toml", |_| {});
    let imported = tilted(&dir, "fmu.toml", |p| {
        p.insert("fmu".to_owned(), fmu.to_str().unwrap().into());
    });
    let (a, b) = (dir.join("native"), dir.join("fmu"));
    run_scenario(&native, &a, &[]).assert_ok("the native plant");
    run_scenario(&imported, &b, &[]).assert_ok("the FMU plant");
    let (a, b) = (Log::read(&a.join("run.mcap")), Log::read(&b.join("run.mcap")));
    assert_eq!(a.of("/truth").len(), 1501, "every step's truth");
    // Truth, measurement, estimate, reference, command: every physical channel, bit for bit.
    assert_same_physics(&a, &b, "FMU plant against the native plant");
    let tilt = |log: &Log, i: usize| log.of("/truth")[i].f64s::<5>("q").unwrap()[2];
    assert!(tilt(&b, 0) == 0.03 && (tilt(&b, 1500) - 0.03).abs() > 0.01, "the robot moved");

    // An FMU plant runs in the plant process only.
    let done = run_scenario(&imported, &dir.join("in"), &["--in-process"]);
    assert_eq!(done.status.code(), Some(2));
    assert!(done.stderr.contains("plant is the FMU") && done.stderr.contains("plant.fmu"));
}

/// The exported FMU's archive, entry by entry, with `edit` applied to each `(name, bytes)`
/// (`None` drops the entry), written to `dir/<name>`.
fn rewritten(
    dir: &TestDir,
    fmu: &Path,
    name: &str,
    edit: impl Fn(&str, Vec<u8>) -> Option<Vec<u8>>,
) -> PathBuf {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let path = dir.join(name);
    let mut out = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).unwrap();
        let entry_name = entry.name().unwrap().into_owned();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        if let Some(bytes) = edit(&entry_name, bytes) {
            out.start_file(entry_name.as_str(), zip::write::SimpleFileOptions::default()).unwrap();
            out.write_all(&bytes).unwrap();
        }
    }
    out.finish().unwrap();
    path
}

/// The archive with `from` replaced by `to` in its model description.
fn described(dir: &TestDir, fmu: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    rewritten(dir, fmu, name, |entry, bytes| {
        if entry != "modelDescription.xml" {
            return Some(bytes);
        }
        let xml = String::from_utf8(bytes).unwrap();
        assert!(xml.contains(from), "the model description has {from}");
        Some(xml.replacen(from, to, 1).into_bytes())
    })
}

#[test]
fn fmus_the_lockstep_cannot_step_are_refused_before_any_process_starts() {
    let dir = TestDir::new("fmu-refused");
    let fmu = export(&dir);
    let not_a_zip = dir.join("text.fmu");
    std::fs::write(&not_a_zip, "not an archive").unwrap();
    let no_binary =
        rewritten(&dir, &fmu, "no-binary.fmu", |e, b| (!e.starts_with("binaries/")).then_some(b));
    let fmi2 = described(&dir, &fmu, "fmi2.fmu", "fmiVersion=\"3.0\"", "fmiVersion=\"2.0\"");
    let model_exchange = described(&dir, &fmu, "me.fmu", "<CoSimulation", "<ModelExchange");
    let clock = "<ModelVariables>\n    <Clock name=\"tick\" valueReference=\"99\" \
                 causality=\"input\" variability=\"discrete\" intervalVariability=\"triggered\"/>";
    let clocked = described(&dir, &fmu, "clocked.fmu", "<ModelVariables>", clock);
    // The FMU, a map entry (FMU variable, plant signal) if any, the cause told.
    type Case<'a> = (&'a Path, Option<(&'a str, &'a str)>, &'a str);
    let cases: [Case; 8] = [
        (&dir.join("missing.fmu"), None, "cannot open"),
        (&not_a_zip, None, "is not an FMU: not a zip archive"),
        (
            &no_binary,
            None,
            "has no binary for this platform (x86_64-linux; it has binaries for: none)",
        ),
        (&fmi2, None, "is an FMI 2.0 FMU"),
        (&model_exchange, None, "has no Co-Simulation interface (it declares [\"ModelExchange\"])"),
        (&clocked, None, "has clocks or clocked variables (tick): they need event mode"),
        (&fmu, Some(("body.roll", "phi_x")), "has no variable `body.roll` for `phi_x`"),
        (
            &fmu,
            Some(("energy", "tau_1")),
            "variable `energy` (for `tau_1`) is Output, not an input",
        ),
    ];
    for (i, (file, map, cause)) in cases.into_iter().enumerate() {
        let scenario = tilted(&dir, &format!("case{i}.toml"), |p| {
            let mut table = toml::Table::new();
            table.insert("path".to_owned(), file.to_str().unwrap().into());
            if let Some((name, signal)) = map {
                let entry = toml::Table::from_iter([(name.to_owned(), signal.into())]);
                table.insert("map".to_owned(), entry.into());
            }
            p.insert("fmu".to_owned(), table.into());
        });
        let out = dir.join(&format!("out{i}"));
        let done = run_scenario(&scenario, &out, &[]);
        assert_eq!(done.status.code(), Some(2), "{}: {}", file.display(), done.stderr);
        let name = file.file_name().unwrap().to_str().unwrap();
        let error = done.stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or_default();
        assert!(error.contains(name) && error.contains(cause), "{name}: {cause}:\n{}", done.stderr);
        assert!(!done.stderr.contains("run id"), "refused before the run: {}", done.stderr);
        assert!(!out.exists(), "nothing written for {name}");
    }
}

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Every process whose command line names run `run_id`.
fn processes_of(run_id: &str) -> Vec<String> {
    let needle = format!("--run-id {run_id}");
    let lines = std::fs::read_dir("/proc").unwrap().flatten().filter_map(|entry| {
        let cmdline = std::fs::read(entry.path().join("cmdline")).ok()?;
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        cmdline.contains(&needle).then_some(cmdline)
    });
    lines.collect()
}

#[test]
fn an_fmu_failing_or_crashing_inside_do_step_is_a_plant_fault_under_the_policy() {
    if !require_tool(PYTHONFMU3, python_has("pythonfmu3")) {
        return;
    }
    let dir = TestDir::new("fmu-fails");
    let built = Command::new("python3")
        .args(["-m", "pythonfmu3", "build", "-f"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu/failing_plant.py"))
        .arg("-d")
        .arg(dir.join(""))
        .output()
        .unwrap();
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    let fmu = dir.join("FailingPlant.fmu");
    // Its outputs have no start values: a tilted start cannot be given to it.
    let tilted_start = tilted(&dir, "tilted.toml", |p| {
        p.insert("fmu".to_owned(), fmu.to_str().unwrap().into());
    });
    let done = run_scenario(&tilted_start, &dir.join("tilted"), &[]);
    let refusal = "FailingPlant.fmu's output `phi_x` has no start value, so the scenario's \
                   initial phi_x = 0.03 cannot be set";
    assert!(done.stderr.contains(refusal), "{}", done.stderr);
    let cases = [
        (0.0, "the FMU {fmu} returned fmi3Discard from fmi3DoStep at step 40", "failed at step 40"),
        (1.0, "the FMU {fmu} returned fmi3Fatal from fmi3DoStep at step 40", "failed at step 40"),
        (
            2.0,
            "the FMU {fmu} crashed (signal 11) inside fmi3DoStep at step 40",
            "killed by signal 11",
        ),
    ];
    for (failure, told, fault) in cases {
        let told = told.replace("{fmu}", fmu.to_str().unwrap());
        let scenario = tilted(&dir, "failing.toml", |p| {
            p.insert("initial_q".to_owned(), toml::Value::try_from([0.0; 5]).unwrap());
            let mut table = toml::Table::new();
            table.insert("path".to_owned(), fmu.to_str().unwrap().into());
            let parameters = [("fail_at_step", 40.0), ("failure", failure)];
            let parameters = parameters.map(|(n, v)| (n.to_owned(), toml::Value::from(v)));
            table.insert("parameters".to_owned(), toml::Table::from_iter(parameters).into());
            p.insert("fmu".to_owned(), table.into());
        });
        let run_id = format!("fmu-fails-{}-{failure}", std::process::id());
        let out = dir.join("out");
        let done = run_scenario(&scenario, &out, &["--run-id", &run_id]);
        let stderr = &done.stderr;
        assert_eq!(done.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&told), "{told}:\n{stderr}");
        assert!(stderr.contains(&format!("plant 2 {fault}")), "{fault}:\n{stderr}");
        assert!(stderr.contains("restart 1 of 1"), "{stderr}");
        let gave_up = "giving up at step 40: the plant process failed 2 times, more than \
                       timing.max_restarts = 1";
        assert!(stderr.contains(gave_up), "{stderr}");
        let summary = cosim_common::summary(&out);
        assert_eq!((&summary["outcome"], &summary["steps"]), (&"aborted".into(), &40.into()));
        assert_eq!(processes_of(&run_id), Vec::<String>::new(), "no process left behind");
    }
}

/// An installed layout (`prefix/bin/ballbot`, as `cargo install` leaves it): `fmu export`
/// says where it looked for the FMU's binary, and finds it in `prefix/lib/`.
#[test]
fn an_installed_ballbot_finds_the_fmu_binary_in_the_lib_beside_its_bin() {
    let dir = TestDir::new("fmu-installed");
    let built = Path::new(env!("CARGO_BIN_EXE_ballbot"));
    let library = format!("{}fmu{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::fs::copy(built, dir.join("bin/ballbot")).unwrap();
    let export = || {
        let mut command = Command::new(dir.join("bin/ballbot"));
        command.env_remove("BALLBOT_FMU_LIBRARY").args(["fmu", "export", "--out"]);
        command.arg(dir.join("plant.fmu")).output().unwrap()
    };
    let missing = export();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(!missing.status.success() && err.contains("bin/../lib/libfmu.so"), "{err}");
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    // `cargo build` leaves the cdylib beside `ballbot`, `cargo test` only in `deps/`.
    let beside = built.with_file_name(&library);
    let source =
        if beside.is_file() { beside } else { built.with_file_name("deps").join(&library) };
    std::fs::copy(source, dir.join("lib").join(&library)).unwrap();
    let found = export();
    assert!(found.status.success(), "{}", String::from_utf8_lossy(&found.stderr));
    assert!(dir.join("plant.fmu").is_file());
}
