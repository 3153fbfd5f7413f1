//! `ballbot compare` on scenario 1, shortened and in process: the report folder holds the table
//! and every figure, and the table's values are the runner's own metrics.

use cli::commands::compare::{self, CompareArgs};
use report::plot::FONT_PATH;
use sim::Scenario;
use sim::metrics::{Criteria, OUTPUTS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const CONTROLLERS: [(&str, &str); 3] =
    [("hsmc-eso", "HSMC-ESO"), ("pd-eso", "PD-ESO"), ("lqr-3d", "LQR-3D")];
const FIGURES: [&str; 6] =
    ["trajectory", "outputs", "velocities", "inputs", "reference_comparison", "disturbance"];

fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name)
}

fn run_compare(out: &Path) -> report::folder::Report {
    let _ = std::fs::remove_dir_all(out);
    let args = CompareArgs {
        scenario: scenario_path("rest_to_rest.toml"),
        controllers: CONTROLLERS.iter().map(|(k, _)| k.to_string()).collect(),
        out: Some(out.to_path_buf()),
        in_process: true,
        duration: Some(5.0),
        ecbf_forms: Vec::new(),
    };
    compare::run(&args).expect("compare runs")
}

/// ISE, ITSE, IAE, ITAE of output `index` recomputed from a run's MCAP file.
fn criteria_from_mcap(path: &Path, index: usize, period: f64) -> [f64; 4] {
    let mut truth = BTreeMap::new();
    let mut reference = BTreeMap::new();
    let mut reader = recording::read_records(path).expect("run.mcap opens");
    for m in reader.by_ref() {
        match m.topic.as_str() {
            "/truth" => {
                truth.insert(m.step().unwrap(), (m.sim_time().unwrap(), m.f64s::<5>("q").unwrap()))
            }
            "/reference" => reference.insert(m.step().unwrap(), (0.0, m.f64s::<5>("q").unwrap())),
            _ => None,
        };
    }
    assert!(reader.warning().is_none(), "{:?}", reader.warning());
    assert_eq!(truth.len(), reference.len());
    let mut c = [0.0; 4];
    for (k, (t, q)) in &truth {
        let e = q[index] - reference[k].1[index];
        c[0] += e * e * period;
        c[1] += t * e * e * period;
        c[2] += e.abs() * period;
        c[3] += t * e.abs() * period;
    }
    c
}

/// The width and height in a PNG's IHDR chunk, if the file starts with the PNG signature.
fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    if bytes.len() < 24 || bytes[..8] != SIGNATURE || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let word = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    Some((word(16), word(20)))
}

#[derive(serde::Deserialize)]
struct SummaryFile {
    controller: String,
    steps: u64,
    max_tilt_rad: f64,
    time_to_goal_s: Option<f64>,
    peak_torque_nm: f64,
    rms_torque_nm: f64,
    metrics: BTreeMap<String, Criteria>,
    law: String,
}

#[test]
fn compare_writes_the_table_summaries_and_every_figure_and_the_table_is_the_runners() {
    assert!(Path::new(FONT_PATH).exists(), "{FONT_PATH} missing: install fonts-dejavu-core");
    let out = std::env::temp_dir().join(format!("ballbot-compare-{}", std::process::id()));
    let report = run_compare(&out);

    // Every figure as SVG and PNG, non-trivial.
    for stem in FIGURES {
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).expect(stem);
        assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "{stem}.svg");
        assert!(svg.len() > 20_000, "{stem}.svg has only {} bytes", svg.len());
        assert!(svg.contains("t [s]") || svg.contains("x [m]"), "{stem}.svg has no axis label");
        let png = std::fs::read(out.join(format!("{stem}.png"))).expect(stem);
        let (w, h) = png_size(&png).unwrap_or_else(|| panic!("{stem}.png is not a PNG"));
        assert!((600..=4000).contains(&w) && (300..=4000).contains(&h), "{stem}.png is {w} x {h}");
        assert!(png.len() > 20_000, "{stem}.png has only {} bytes", png.len());
    }
    for stem in ["outputs", "velocities", "inputs", "trajectory"] {
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).expect(stem);
        for (_, label) in CONTROLLERS {
            assert!(svg.contains(label), "{stem}.svg has no legend entry {label}");
        }
    }
    let outputs = std::fs::read_to_string(out.join("outputs.svg")).expect("outputs.svg");
    assert!(outputs.contains("tilt bound"), "the tilt bound is drawn and labelled");

    // The table lists every output for every controller in the paper's order, and its values
    // are exactly the metrics the runner accumulated while running (summary.json), recomputed
    // from the collected trace: nothing lost between the lockstep and the table.
    let summaries: BTreeMap<String, SummaryFile> = CONTROLLERS
        .iter()
        .map(|(key, label)| {
            let text = std::fs::read_to_string(out.join(key).join("summary.json")).expect(key);
            let s: SummaryFile = serde_json::from_str(&text).expect("summary.json parses");
            assert_eq!(s.law, *key);
            assert_eq!(s.steps, 5000);
            assert!(!s.controller.is_empty());
            (label.to_string(), s)
        })
        .collect();
    let csv = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("output,controller,ise,itse,iae,itae"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 15);
    for (i, row) in rows.iter().enumerate() {
        let (output, label) = (OUTPUTS[i / 3], CONTROLLERS[i % 3].1);
        assert_eq!(row[..2], [output, label], "row {i}");
        let runner = summaries[label].metrics[output];
        let values: Vec<f64> = row[2..].iter().map(|v| v.parse().expect("number")).collect();
        assert_eq!(values, [runner.ise, runner.itse, runner.iae, runner.itae], "{output} {label}");
        assert!(runner.ise > 0.0 || output == "phi_z", "{output} {label}: a run tracks with error");
    }
    for (m, (_, label)) in report.metrics.iter().zip(CONTROLLERS) {
        let s = &summaries[label];
        assert_eq!(m.max_tilt_rad, s.max_tilt_rad, "{label}");
        assert_eq!(m.time_to_goal_s, s.time_to_goal_s, "{label}");
        assert_eq!(m.peak_torque_nm, s.peak_torque_nm, "{label}");
        assert_eq!(m.rms_torque_nm, s.rms_torque_nm, "{label}");
        assert_eq!(m.stayed_inside(), m.fraction_inside_bound == 1.0, "{label}");
    }
    // And the same values come back from each controller's MCAP log: the criteria recomputed
    // from its /truth and /reference channels, step by step as the runner sums them.
    for (i, row) in rows.iter().enumerate() {
        let (output, key) = (i / 3, CONTROLLERS[i % 3].0);
        let logged = criteria_from_mcap(&out.join(key).join("run.mcap"), output, 0.001);
        let values: Vec<f64> = row[2..].iter().map(|v| v.parse().expect("number")).collect();
        for (v, l) in values.iter().zip(logged) {
            assert!(
                (v - l).abs() <= 1e-12 * v.abs().max(1e-300),
                "{key} {}: table {v}, MCAP {l}",
                OUTPUTS[output]
            );
        }
    }
    let md = std::fs::read_to_string(out.join("table.md")).expect("table.md");
    assert!(md.contains("| output | controller | ISE | ITSE | IAE | ITAE |"));
    assert!(md.contains("| phi_x | PD-ESO |"));

    // The scenario each controller ran (the one its processes would load) is the shortened
    // scenario with that law.
    let base = Scenario::load(&scenario_path("rest_to_rest.toml")).expect("scenario");
    for (key, _) in CONTROLLERS {
        let written = Scenario::load(&out.join(key).join("scenario.toml")).expect("scenario.toml");
        let law = supervisor::role::parse_law(key).expect("law");
        let expected = compare::with_law(
            &compare::shortened(&base, Some(5.0), Path::new("x")).expect("shortened"),
            law,
        );
        assert_eq!(written, expected, "{key}/scenario.toml");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_arguments_are_refused_with_the_reason() {
    let out = std::env::temp_dir().join(format!("ballbot-compare-bad-{}", std::process::id()));
    let args = |controllers: &[&str], duration| CompareArgs {
        scenario: scenario_path("rest_to_rest.toml"),
        controllers: controllers.iter().map(|s| s.to_string()).collect(),
        out: Some(out.clone()),
        in_process: true,
        duration,
        ecbf_forms: Vec::new(),
    };
    let forms = |controllers: &[&str], forms: &[&str]| CompareArgs {
        ecbf_forms: forms.iter().map(|s| s.to_string()).collect(),
        ..args(controllers, Some(1.0))
    };
    let err = compare::run(&forms(&["hsmc-eso"], &["polygon", "cone"])).expect_err("unknown form");
    let text = format!("{err:#}");
    assert!(text.contains("`cone`") && text.contains("polygon, paper"), "{text}");
    let err = compare::run(&forms(&["hsmc-eso"], &["paper", "paper"])).expect_err("twice");
    assert!(format!("{err:#}").contains("twice"), "{err:#}");
    let err = compare::run(&forms(&["pd-eso"], &["paper"])).expect_err("no barrier to vary");
    assert!(format!("{err:#}").contains("none of the controllers"), "{err:#}");
    let err = compare::run(&args(&["hsmc-eso", "pid"], None)).expect_err("unknown law");
    assert!(format!("{err:#}").contains("pid"), "{err:#}");
    let err = compare::run(&args(&["pd-eso", "pd-eso"], None)).expect_err("twice");
    assert!(format!("{err:#}").contains("twice"), "{err:#}");
    let err = compare::run(&args(&["pd-eso"], Some(-1.0))).expect_err("negative duration");
    assert!(format!("{err:#}").contains("duration"), "{err:#}");
    assert!(!out.exists(), "nothing is written for bad arguments");
}

/// `--ecbf-forms polygon,paper` on scenario 1 (its first second: the paper's cone falls back
/// at t = 0.28 s as the body crosses upright): HSMC-ESO runs under both forms, each its own
/// row of the table, folder, `summary.json` and legend entry, and the QP-fallback counts read
/// back from the summaries show the cone losing its authority and the polygon keeping it; the
/// baseline, with no tilt barrier, runs once.
#[test]
fn compare_runs_hsmc_eso_under_both_tilt_barriers_side_by_side() {
    let out = std::env::temp_dir().join(format!("ballbot-compare-forms-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = CompareArgs {
        scenario: scenario_path("rest_to_rest.toml"),
        controllers: vec!["hsmc-eso".into(), "pd-eso".into()],
        out: Some(out.clone()),
        in_process: true,
        duration: Some(1.0),
        ecbf_forms: vec!["polygon".into(), "paper".into()],
    };
    let report = compare::run(&args).expect("compare runs");
    let runs = [
        ("hsmc-eso-polygon", "HSMC-ESO (polygon)", Some("polygon")),
        ("hsmc-eso-paper", "HSMC-ESO (paper cone)", Some("paper")),
        ("pd-eso", "PD-ESO", None),
    ];
    assert_eq!(report.metrics.len(), runs.len());
    let mut fallbacks = BTreeMap::new();
    for (i, (dir, label, form)) in runs.iter().enumerate() {
        let text = std::fs::read_to_string(out.join(dir).join("summary.json")).expect(dir);
        let json: serde_json::Value = serde_json::from_str(&text).expect("summary.json parses");
        assert_eq!(json["ecbf_form"].as_str(), *form, "{dir}");
        assert_eq!(json["steps"].as_u64(), Some(1000), "{dir}");
        let count = json["qp_fallbacks"].as_u64().unwrap_or_else(|| panic!("{dir}: count"));
        assert_eq!(count as usize, report.metrics[i].qp_fallbacks, "{dir}");
        fallbacks.insert(*dir, count);
        assert!(out.join(dir).join("run.mcap").exists(), "{dir}/run.mcap");
        let written = Scenario::load(&out.join(dir).join("scenario.toml")).expect(dir);
        let ran = written.controller.config.ecbf.form.name();
        assert_eq!(ran, form.unwrap_or("polygon"), "{dir} ran its form");
        let row = format!("| {label} | ");
        let md = &report.markdown;
        let line = md.lines().find(|l| l.starts_with(&row) && l.matches('|').count() == 10);
        let line = line.unwrap_or_else(|| panic!("table.md has no tilt row for {label}"));
        assert!(line.trim_end().ends_with(&format!("| {count} |")), "{line}");
    }
    println!("QP fallbacks in the first second: {fallbacks:?}");
    assert!(fallbacks["hsmc-eso-paper"] > 0, "the paper's cone falls back crossing upright");
    assert_eq!(fallbacks["hsmc-eso-polygon"], 0, "the polygon's hard QP stays feasible");
    let csv = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    for (_, label, _) in runs {
        assert_eq!(csv.matches(&format!(",{label},")).count(), 5, "{label}: one row per output");
    }
    for stem in FIGURES.iter().filter(|s| **s != "reference_comparison" && **s != "disturbance") {
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).expect(stem);
        for (_, label, _) in runs {
            assert!(svg.contains(label), "{stem}.svg has no legend entry {label}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
