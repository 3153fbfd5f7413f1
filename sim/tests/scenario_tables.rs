//! Issue 27: every table of a scenario file refuses a key it does not have, at the key's line
//! and column, and every number is range-checked before a run starts.

use sim::{Scenario, ScenarioError};
use std::path::Path;

/// Parses `text`; the error it must give.
fn refused(text: &str) -> ScenarioError {
    match Scenario::parse(text, Path::new("typo.toml")) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// The line, column and message of the syntax error `text` must give.
fn syntax_error(text: &str) -> (usize, usize, String) {
    match refused(text) {
        ScenarioError::Syntax { line, column, message, .. } => (line, column, message),
        other => panic!("not a syntax error: {other}\n{text}"),
    }
}

/// 1-based line and column of the first `needle` in `text`.
fn position(text: &str, needle: &str) -> (usize, usize) {
    let offset = text.find(needle).unwrap_or_else(|| panic!("{needle} not in {text}"));
    let before = &text[..offset];
    (before.matches('\n').count() + 1, offset - before.rfind('\n').map_or(0, |i| i + 1) + 1)
}

const HEAD: &str = "name = \"typo\"\nduration_s = 2.0\n";

/// One table each, with a mistyped key (its first occurrence in the snippet).
const TYPOS: [(&str, &str, &str); 23] = [
    ("safety", "[safety]\nfiltr = \"tilt\"\n", "filtr"),
    ("top level", "nmae = \"x\"\n", "nmae"),
    ("params", "[params]\nm_a = 2.0\nm_aa = 1.0\n", "m_aa"),
    ("plant", "[plant]\nsubstep = 2\n", "substep"),
    (
        "plant.noise",
        "[plant.noise]\nstd_dev = [0.0, 0.0, 0.0, 0.0, 0.0]\nseed = 1\nsed = 2\n",
        "sed",
    ),
    (
        "plant.pushes",
        "[[plant.pushes]]\nforce = [1.0, 0.0, 0.0]\nheight = 0.3\nstart = 1.0\nduration = 0.1\n\
         forse = 3.0\n",
        "forse",
    ),
    ("plant.friction", "[plant.friction]\nbal = 0.1\n", "bal"),
    ("estimator", "[estimator]\ngama = [3.0, 3.0, 1.0]\n", "gama"),
    ("controller", "[controller]\nlaw = \"pd-eso\"\nthta_max = 0.1\n", "thta_max"),
    ("controller, law", "[controller]\nlwa = \"pd-eso\"\n", "lwa"),
    ("controller, tau_max", "[controller]\ntau_mx = 5.0\n", "tau_mx"),
    (
        "controller with exec",
        "[controller]\nexec = [\"python3\", \"c.py\"]\ntheta_mx = 0.1\n",
        "theta_mx",
    ),
    (
        "controller.gains",
        "[controller]\nlaw = \"hsmc-eso\"\n[controller.gains]\nk1 = 2.0\n",
        "gains",
    ),
    ("controller.ecbf", "[controller.ecbf]\nk = [10.0, 10.0]\nkk = 1.0\n", "kk"),
    ("controller.hsmc", "[controller]\nlaw = \"hsmc-eso\"\n[controller.hsmc]\nk9 = 1.0\n", "k9"),
    ("controller.pd", "[controller.pd]\nkp3 = 1.0\n", "kp3"),
    ("controller.lqr", "[controller.lqr]\nqq = 1.0\n", "qq"),
    ("controller.yaw", "[controller.yaw]\nki = 1.0\n", "ki"),
    ("planner", "[planner]\ngaol = [5.0, 5.0]\n", "gaol"),
    ("planner.map", "[planner.map]\nx_mn = 0.0\n", "x_mn"),
    ("planner.rrt", "[planner]\nmode = \"rrt\"\n[planner.rrt]\niteration = 5\n", "iteration"),
    ("timing", "[timing]\nstep_deadline = 5.0\n", "step_deadline"),
    ("events", "[[events]]\nat = 1.0\ncontroller = \"pd-eso\"\natt = 2.0\n", "att"),
];

#[test]
fn a_typo_in_every_table_is_refused_at_its_line_and_column() {
    for (table, snippet, typo) in TYPOS {
        let text = format!("{HEAD}{snippet}");
        let (line, column) = position(&text, typo);
        let (l, c, message) = syntax_error(&text);
        assert_eq!((l, c), (line, column), "{table}: {message}");
        assert!(message.starts_with(&format!("unknown field `{typo}`")), "{table}: {message}");
    }
}

#[test]
fn a_typo_in_a_fault_is_refused_at_its_line() {
    let text = format!("{HEAD}[[faults]]\nstep = 10\nkind = \"error\"\nstpe = 3\n");
    let (line, _, message) = syntax_error(&text);
    assert_eq!(line, 6, "{message}");
    assert!(message.starts_with("unknown field `stpe`"), "{message}");
}

#[test]
fn a_typo_in_an_obstacle_is_refused_at_its_line_and_a_missing_key_at_its_table() {
    let obstacle =
        |keys: &str| format!("{HEAD}[planner]\nmode = \"obstacle\"\n[[planner.obstacles]]\n{keys}");
    let text =
        obstacle("kind = \"rectangle\"\ncenter = [2.0, 2.0]\nsize = [0.5, 0.5]\nangel = 3.0\n");
    let (line, column, message) = syntax_error(&text);
    assert_eq!((line, column), (9, 1), "{message}");
    assert!(message.starts_with("unknown field `angel`, expected one of `kind`"), "{message}");
    let text = obstacle("kind = \"rotated_rectangle\"\ncenter = [2.0, 2.0]\nsize = [0.5, 0.5]\n");
    let (line, _, message) = syntax_error(&text);
    assert_eq!(line, 5, "{message}");
    assert!(message.contains("a rotated_rectangle obstacle needs `angle_deg`"), "{message}");
}

#[test]
fn the_controller_table_names_exec_among_its_keys() {
    let text = format!("{HEAD}[controller]\nexce = [\"python3\", \"c.py\"]\n");
    let message = refused(&text).to_string();
    assert!(message.contains("typo.toml:4:1: unknown field `exce`, expected one of"), "{message}");
    assert!(message.contains("`exec`"), "{message}");
}

#[test]
fn a_bad_value_in_a_controller_sub_table_is_refused_at_its_line() {
    let text = format!("{HEAD}[controller]\nlaw = \"pd-eso\"\n[controller.pd]\nkp1 = \"one\"\n");
    let (line, column, message) = syntax_error(&text);
    assert_eq!((line, column), (6, 7), "{message}");
    assert!(message.contains("invalid type: string \"one\""), "{message}");
}

#[test]
fn every_duration_and_count_is_range_checked() {
    let cases = [
        (
            "[timing]\nstep_deadline_ms = 1e300\n",
            "timing.step_deadline_ms = 1e300 must be > 0 and at most 3600000 (one hour)",
        ),
        ("[timing]\nstep_deadline_ms = 0.0\n", "timing.step_deadline_ms = 0 must be > 0"),
        (
            "[timing]\nstartup_deadline_ms = inf\n",
            "timing.startup_deadline_ms = inf must be > 0 and at most 3600000",
        ),
        (
            "[[faults]]\nstep = 5\nkind = \"slow\"\nms = 1e20\n",
            "faults[0].ms = 1e20 must be > 0 and at most 3600000",
        ),
        (
            "[plant]\nsubsteps = 4000000000\n",
            "plant.substeps = 4000000000 must be at least 1 and at most 1000",
        ),
        ("[plant]\nsubsteps = 0\n", "plant.substeps = 0 must be at least 1 and at most 1000"),
        ("control_period_s = 1e-12\n", "is 2000000000000 steps, more than 100000000"),
    ];
    for (snippet, expected) in cases {
        let text = format!("{HEAD}{snippet}");
        match refused(&text) {
            ScenarioError::Invalid { message, .. } => {
                assert!(message.contains(expected), "{snippet}: {message}")
            }
            other => panic!("{snippet}: not a value error: {other}"),
        }
    }
}

#[test]
fn every_safety_filter_is_taken_and_a_bad_obstacle_rate_is_refused() {
    let parse = |table: &str| {
        let text = format!("{HEAD}[safety]\n{table}\n");
        Scenario::parse(&text, Path::new("s.toml"))
    };
    for filter in ["off", "tilt", "tilt+obstacles"] {
        let scenario = parse(&format!("filter = \"{filter}\"")).expect(filter);
        assert_eq!(scenario.safety.filter.name(), filter);
    }
    let text = parse("filter = \"tilt+obstacles\"\nobstacle_rate = -1.0")
        .expect_err("a negative rate")
        .to_string();
    assert!(text.contains("safety.obstacle_rate") && text.contains("> 0"), "{text}");
}
