//! The published results regenerate themselves: the README's generated section, the figures
//! marked in its prose and `docs/results.md` are exactly what `ballbot results` writes from the
//! code as it is, so a change that moves a number (a gain, the planner, a law) fails here,
//! naming the line. The figures behind claims are asserted too: the tracking tube
//! (`[planner] tracking_margin`) keeps every run of the seeded, noisy sweep of scenario 3 clear
//! of the obstacles, and without it some law clips one; and the pushes towards the nearest
//! obstacle show what the in-loop barrier holds and where braking within the tilt bound ends.
//! The movers sweeps (50 seeds of scenario 3 with 1 to 3 movers, every law, replanned and
//! static) are read from `docs/sweeps/`, their first seeds re-run bit for bit, their claims
//! asserted, and the figure of their paths decoded and looked at.
//! The benchmarks' figures the README quotes (`<!--b:BENCH.NAME-->`) are held to the committed
//! files under `docs/bench/`: a README whose figure moved fails the check at once, naming the
//! figure and its line.

mod cosim_common;

use cosim_common::*;

#[test]
fn the_published_results_are_what_the_code_produces() {
    let dir = TestDir::new("results");
    let figures = dir.join("figures.json");
    let plots = dir.join("plots");
    let (figures_arg, plots_arg) = (figures.to_str().unwrap(), plots.to_str().unwrap());
    let checked = run(&["results", "--check", "--figures", figures_arg, "--plots", plots_arg]);
    assert!(
        checked.status.success(),
        "the README or docs/results.md no longer match the code; regenerate with \
         `cargo run --release -- results` and review the diff:\n{}",
        checked.stderr
    );
    let text = std::fs::read_to_string(&figures).expect("the figures");
    let figures: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    let count = |name: &str| -> u64 {
        figures[name].as_str().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name}"))
    };
    assert_eq!(count("tube_runs"), 3 * count("clearance_seeds"), "every law ran every seed");
    assert_eq!(count("tube_clear"), count("tube_runs"), "with the tube every run is clear");
    assert!(count("bare_clipping") > 0, "without the tube some law clips an obstacle");
    // The pushes towards the nearest obstacle (README, "Obstacles in the loop"): the barrier
    // holds 10 N and keeps more than without it; 40 N leaves the robot faster than braking
    // within the tilt bound can stop in the clearance left, and the filter says it gave.
    let metres = |name: &str| -> f64 {
        figures[name].as_str().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name}"))
    };
    assert!(metres("push10_with") >= 0.0, "10 N: the footprint stays clear");
    assert!(metres("push10_with") > metres("push10_without") + 0.005, "10 N: the barrier helps");
    assert!(metres("braking_distance") > metres("push40_gap"), "40 N cannot be braked in time");
    assert!(metres("push40_with") < 0.0 && count("push40_relaxed") > 0, "40 N: it gives, flagged");
    // The movers (README, "People walking through the room"): the barrier keeps the robot off
    // the two people of indoor_movers.toml.
    assert!(metres("movers_tilt_people") < 0.0, "without the barrier the robot walks into them");
    assert!(metres("movers_guarded") >= 0.0 && metres("movers_replan") >= 0.0, "kept clear");
    // The movers sweeps (README, "The movers sweeps"; their first seeds re-run bit for bit by
    // the check above): no run of either has a QP fallback step; replanned, every run of every
    // law keeps `min_clearance_m >= 0` and at least 95 % reach the goal, and the static plan
    // collides in some runs and keeps less clearance.
    let seeds = count("sweep_movers_seeds");
    assert_eq!((seeds, figures["sweep_movers"].as_str()), (50, Some("1-3")));
    for law in ["hsmc", "pd", "lqr"] {
        let replanned = |what: &str| count(&format!("sweep_replan_{law}_{what}"));
        let fixed = |what: &str| count(&format!("sweep_static_{law}_{what}"));
        assert_eq!(replanned("clear") + replanned("touch"), seeds, "{law}");
        assert_eq!(fixed("clear") + fixed("touch"), seeds, "{law}");
        assert_eq!((replanned("fallback_runs"), fixed("fallback_runs")), (0, 0), "{law}");
        assert_eq!(replanned("touch"), 0, "{law}: every replanned run keeps clear");
        assert!(20 * replanned("arrived") >= 19 * seeds, "{law}: 95 % of the runs arrive");
        assert!(fixed("touch") > 0, "{law}: the static plan collides with a mover in some run");
        let least = |v: &str| metres(&format!("sweep_{v}_{law}_least"));
        assert!(least("replan") > least("static"), "{law}: replanning keeps more clearance");
    }
    the_movers_figure_shows_the_paths_and_the_movers(&plots.join("movers_paths.png"));
}

/// The figure of the movers sweeps' re-run seeds: one floor panel per seed, as large as
/// `report` lays it out, with each law's colour and the movers' on enough pixels to be lines.
fn the_movers_figure_shows_the_paths_and_the_movers(png: &std::path::Path) {
    use report::figures::{map_panel_size, run_color};
    use report::movers_figure::MOVER_COLOR;
    let (rgb, [w, h]) = viz::screenshot::read_rgb(png).expect("the movers figure decodes");
    let scenario = sim::Scenario::load(&scenario("indoor_rrt_cone")).unwrap();
    let map = report::map::MapDrawing::new(scenario.planner.as_ref().unwrap(), None).unwrap();
    let (pw, ph) = map_panel_size(&map);
    assert_eq!((w, h), (pw, 3 * ph + 2 * 30 + 10), "three panels under a two-line title");
    let pixels =
        |c: report::plot::Rgb| rgb.chunks_exact(3).filter(|p| *p == [c.0, c.1, c.2]).count();
    // PD-ESO's and LQR-3D's paths nearly coincide, and the later law is drawn over the
    // earlier, so a law's own pixels are those of a line where the other's leaves it.
    for law in controller::Law::ALL {
        let n = pixels(run_color(report::Variant::of(law)));
        assert!(n > 1000, "{}: {n} pixels of its colour", law.label());
    }
    let movers = pixels(MOVER_COLOR);
    assert!(movers > 1000, "the movers' tracks: {movers} pixels");
}

/// The README with the text of its first benchmark figure replaced by `text`, in `dir`, and
/// that marker's line and name.
fn readme_with_first_bench_figure(
    dir: &TestDir,
    text: &str,
) -> (std::path::PathBuf, usize, String) {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find("<!--b:").expect("the README quotes a benchmark figure");
    let name_end = start + readme[start..].find("-->").unwrap();
    let name = readme[start + "<!--b:".len()..name_end].to_owned();
    let value_start = name_end + "-->".len();
    let value_end = value_start + readme[value_start..].find("<!--/b-->").unwrap();
    assert_ne!(&readme[value_start..value_end], text);
    let line = 1 + readme[..start].matches('\n').count();
    let path = dir.join("README.md");
    let changed = format!("{}{text}{}", &readme[..value_start], &readme[value_end..]);
    std::fs::write(&path, changed).unwrap();
    (path, line, name)
}

/// `ballbot results --check` of the README at `readme`, writing nothing (the check fails
/// before the results page is reached).
fn check_readme(readme: &std::path::Path, dir: &TestDir) -> Finished {
    let out = dir.join("results.md");
    let (readme, out) = (readme.to_str().unwrap(), out.to_str().unwrap());
    run(&["results", "--check", "--readme", readme, "--out", out])
}

#[test]
fn a_readme_whose_benchmark_figure_moved_fails_the_check_naming_it_and_its_line() {
    let dir = TestDir::new("results-bench");
    let (readme, line, name) = readme_with_first_bench_figure(&dir, "999.9");
    let checked = check_readme(&readme, &dir);
    assert!(!checked.status.success(), "a moved figure must fail the check");
    let wanted = format!("line {line}: the figure `b:{name}` reads `999.9`");
    assert!(checked.stderr.contains(&wanted), "{wanted:?} not in:\n{}", checked.stderr);

    let renamed = std::fs::read_to_string(&readme).unwrap().replacen(
        &format!("<!--b:{name}-->"),
        "<!--b:lockstep.no_such_figure-->",
        1,
    );
    std::fs::write(&readme, renamed).unwrap();
    let checked = check_readme(&readme, &dir);
    assert!(!checked.status.success());
    let wanted = format!("line {line}: no figure is named `lockstep.no_such_figure`");
    assert!(checked.stderr.contains(&wanted), "{wanted:?} not in:\n{}", checked.stderr);
}
