//! `ballbot sweep` is reproducible: the same seeds give the same numbers, whatever the number of
//! threads, and other seeds give other numbers.

use std::path::{Path, PathBuf};
use supervisor::commands::sweep::{self, SweepArgs};

fn args(out: PathBuf, first_seed: u64, threads: usize) -> SweepArgs {
    SweepArgs {
        scenario: Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/rest_to_rest.toml"),
        seeds: 3,
        first_seed,
        controllers: vec!["hsmc-eso".into(), "lqr-3d".into()],
        out: Some(out),
        duration: Some(8.0),
        threads: Some(threads),
        max_push: 40.0,
        param_spread: 0.2,
        noise: true,
    }
}

#[test]
fn same_seeds_same_numbers_on_any_number_of_threads() {
    let dir = std::env::temp_dir().join(format!("ballbot-sweep-{}", std::process::id()));
    let one = sweep::run(&args(dir.join("one"), 11, 1)).expect("sweep on 1 thread");
    let two = sweep::run(&args(dir.join("two"), 11, 2)).expect("sweep on 2 threads");
    let other = sweep::run(&args(dir.join("other"), 12, 2)).expect("sweep from seed 12");

    assert_eq!(one.runs.len(), 6);
    assert!(one.runs.iter().all(|r| r.result.is_some()), "{:?}", one.runs);
    assert_eq!(one, two, "same seeds, different thread counts");
    let read = |sub: &str| std::fs::read(dir.join(sub).join("sweep.json")).expect("sweep.json");
    assert_eq!(read("one"), read("two"), "sweep.json byte for byte");
    assert_eq!(
        std::fs::read(dir.join("one/sweep.md")).expect("md"),
        std::fs::read(dir.join("two/sweep.md")).expect("md")
    );

    // Seeds 12, 13 are shared with the first sweep (11, 12, 13): same variation, same result.
    for seed in [12, 13] {
        let pick = |s: &sweep::SweepResult| {
            s.runs.iter().filter(|r| r.seed == seed).cloned().collect::<Vec<_>>()
        };
        assert_eq!(pick(&one), pick(&other), "seed {seed}");
    }
    // Seed 11 and seed 14 differ, in the variation and in the numbers.
    assert_ne!(one.variations[0], other.variations[2]);
    assert_ne!(one.runs[0].result, other.runs[4].result);

    // The fraction inside the bound counts the runs whose max tilt stayed within it (with the
    // stated discretisation allowance).
    let bound = one.tilt_bound_rad + sweep::TILT_TOLERANCE_RAD;
    for d in &one.distributions {
        let key = if d.controller == "HSMC-ESO" { "hsmc-eso" } else { "lqr-3d" };
        let inside = one
            .runs
            .iter()
            .filter(|r| r.controller == key)
            .filter(|r| r.result.as_ref().is_some_and(|x| x.max_tilt_rad <= bound))
            .count();
        assert_eq!(d.inside_bound, inside, "{}", d.controller);
        assert_eq!(d.fraction_inside_bound, inside as f64 / 3.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
