//! The figures of the README's "People walking through the room" and "Online replanning"
//! paragraphs: HSMC-ESO on `indoor_movers.toml` under the tilt filter alone, under
//! `"tilt+obstacles"` and with online replanning (`[planner] replan`), and the seeded sweeps of
//! scenario 3 with 1 to 3 random movers ([`MOVERS`]) under `"tilt+obstacles"`, every law,
//! replanned and with the static plan (issue 32's "Show").
//!
//! The two sweeps ([`SEEDS`] seeds x 3 laws each) take longer than the tests may, so they are
//! committed under `docs/sweeps/` (`movers-replanned/`, `movers-static/`, the `sweep.json` and
//! `sweep.md` that `ballbot sweep` writes), written by `ballbot results --sweeps`. Every
//! `ballbot results` reads them and runs their first [`RERUN_SEEDS`] seeds under every law
//! again, failing when one is not the committed run bit for bit; those runs' paths and movers
//! are the figure [`PLOT_STEM`].

use super::differ::{Figure, arrival_text, metres, sweep_on_all_cores};
use crate::commands::compare::with_law;
use crate::commands::sweep::{
    Definition, MoverCount, Ranges, RunResult, SweepResult, parallel_map, rerun, write_result,
};
use anyhow::{Context, Result, anyhow, bail};
use bus::samples::{PlantTruth, Sample, command_flags};
use controller::Law;
use controller::config::SafetyMode;
use report::RunTrace;
use report::map::MapDrawing;
use report::movers_figure::{PathRun, SeedPaths, movers_paths};
use sim::Scenario;
use sim::lockstep::{SampleSink, run_in_process};
use std::any::Any;
use std::path::Path;

/// `scenario` with HSMC-ESO, the obstacle filter on and replanning as `replan` says.
fn guarded(scenario: &Scenario, filter: SafetyMode, replan: bool) -> Scenario {
    let mut s = with_law(scenario, Law::HsmcEso);
    s.safety.filter = filter;
    if let Some(planner) = &mut s.planner {
        planner.replan = replan;
    }
    s
}

/// The names of one run's figures: its `min_clearance_m`, the clearance from the people
/// alone, the arrival, and the commands that relaxed the obstacle rows or fell back.
type RunNames = [&'static str; 5];

/// The figures of one in-process run of `scenario`, named by `names`.
fn run(names: RunNames, scenario: &Scenario) -> Result<Vec<Figure>> {
    let mut trace = RunTrace::new();
    let summary = run_in_process(scenario, &mut trace)?;
    let least =
        summary.min_clearance_m.ok_or_else(|| anyhow!("{} has no movers", scenario.name))?;
    let values = [
        metres(least),
        metres(trace.mover_clearance(scenario)),
        arrival_text(&summary),
        trace.commands_flagged(command_flags::OBSTACLE_RELAXED).to_string(),
        trace.commands_flagged(command_flags::QP_FALLBACK).to_string(),
    ];
    Ok(names.into_iter().zip(values).collect())
}

/// Seeds of each committed movers sweep.
pub const SEEDS: u64 = 50;

/// Movers each seed of the sweeps adds (drawn from the seed).
pub const MOVERS: MoverCount = MoverCount { min: 1, max: 3 };

/// Seeds (the first ones) of each sweep that `ballbot results` runs again, traced: for the
/// check against the committed file and for the figure of the paths.
pub const RERUN_SEEDS: u64 = 3;

/// The stem of the figure of the re-run seeds' paths and movers.
pub const PLOT_STEM: &str = "movers_paths";

/// The two sweeps: replanned online (`[planner] replan = true`) and the static plan, with the
/// folder under the sweeps' folder each is committed in and the prefix of its figures.
const SWEEPS: [(bool, &str, &str); 2] =
    [(true, "movers-replanned", "sweep_replan"), (false, "movers-static", "sweep_static")];

/// The figures' names per sweep (as [`SWEEPS`]) and law (as [`Law::ALL`]): runs that keep
/// `min_clearance_m >= 0`, runs that do not, the least clearance, runs that arrive, runs with
/// a QP fallback step.
const SWEPT: [[[&str; 5]; 3]; 2] = [
    [
        [
            "sweep_replan_hsmc_clear",
            "sweep_replan_hsmc_touch",
            "sweep_replan_hsmc_least",
            "sweep_replan_hsmc_arrived",
            "sweep_replan_hsmc_fallback_runs",
        ],
        [
            "sweep_replan_pd_clear",
            "sweep_replan_pd_touch",
            "sweep_replan_pd_least",
            "sweep_replan_pd_arrived",
            "sweep_replan_pd_fallback_runs",
        ],
        [
            "sweep_replan_lqr_clear",
            "sweep_replan_lqr_touch",
            "sweep_replan_lqr_least",
            "sweep_replan_lqr_arrived",
            "sweep_replan_lqr_fallback_runs",
        ],
    ],
    [
        [
            "sweep_static_hsmc_clear",
            "sweep_static_hsmc_touch",
            "sweep_static_hsmc_least",
            "sweep_static_hsmc_arrived",
            "sweep_static_hsmc_fallback_runs",
        ],
        [
            "sweep_static_pd_clear",
            "sweep_static_pd_touch",
            "sweep_static_pd_least",
            "sweep_static_pd_arrived",
            "sweep_static_pd_fallback_runs",
        ],
        [
            "sweep_static_lqr_clear",
            "sweep_static_lqr_touch",
            "sweep_static_lqr_least",
            "sweep_static_lqr_arrived",
            "sweep_static_lqr_fallback_runs",
        ],
    ],
];

/// Where the movers sweeps are: their folder, and whether to run them in full and write them
/// there (`ballbot results --sweeps`) rather than read them.
pub struct SweepFiles<'a> {
    /// The folder of the committed sweeps (`docs/sweeps`).
    pub dir: &'a Path,
    /// Run them in full and write them.
    pub rewrite: bool,
}

/// The movers sweep of `cone3` (scenario 3), every law, the obstacle filter on, replanned as
/// `replan` says.
fn definition(cone3: &Scenario, replan: bool) -> Definition {
    Definition {
        scenario: guarded(cone3, SafetyMode::TiltObstacles, replan),
        ranges: Ranges { push_force_max: 0.0, movers: MOVERS, ..Ranges::default() },
        controllers: Law::ALL.iter().map(|l| l.name().to_owned()).collect(),
        first_seed: 1,
        seeds: SEEDS,
    }
}

/// The sweep of `definition` committed in `folder` (`sweep.json`), or, with `rewrite`, run in
/// full and written there by the sweep's own writer.
fn committed(definition: &Definition, folder: &Path, rewrite: bool) -> Result<SweepResult> {
    if rewrite {
        let started = std::time::Instant::now();
        let result = sweep_on_all_cores(definition)?;
        write_result(folder, &result)?;
        eprintln!(
            "wrote {}: {} runs in {:.0} s",
            folder.display(),
            result.runs.len(),
            started.elapsed().as_secs_f64()
        );
        return Ok(result);
    }
    let path = folder.join("sweep.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!("reading {} (write it with `ballbot results --sweeps`)", path.display())
    })?;
    let result: SweepResult =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let runs = definition.seeds as usize * definition.controllers.len();
    if result.ranges != definition.ranges || result.runs.len() != runs {
        bail!(
            "{} is another sweep ({}, {} runs; the code's is {}, {runs} runs): rewrite it with \
             `ballbot results --sweeps`",
            path.display(),
            result.ranges,
            result.runs.len(),
            definition.ranges
        );
    }
    Ok(result)
}

/// The ball's path of a run: the centre of every truth sample.
#[derive(Default)]
struct PathSink(Vec<(f64, f64)>);

impl SampleSink for PathSink {
    fn record<T: Sample>(&mut self, sample: &T) {
        if let Some(t) = (sample as &dyn Any).downcast_ref::<PlantTruth>() {
            self.0.push((t.q[0], t.q[1]));
        }
    }
}

/// Runs the first [`RERUN_SEEDS`] seeds of both sweeps under every law again, on every core,
/// and fails naming the file, seed and law when a run is not, bit for bit, the committed one;
/// returns each seed's paths and movers.
fn rerun_committed(
    definitions: &[Definition; 2],
    results: &[SweepResult; 2],
    dir: &Path,
) -> Result<Vec<SeedPaths>> {
    let jobs: Vec<(usize, u64, Law)> = (0..RERUN_SEEDS)
        .flat_map(|i| (0..2).flat_map(move |v| Law::ALL.iter().map(move |&law| (v, i, law))))
        .collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let runs = parallel_map(&jobs, threads, |&(v, i, law)| {
        let mut path = PathSink::default();
        (rerun(&definitions[v], i, law, &mut path), path.0)
    });
    let mut seeds: Vec<SeedPaths> = Vec::new();
    for (&(v, i, law), (line, points)) in jobs.iter().zip(runs) {
        let file = dir.join(SWEEPS[v].1).join("sweep.json");
        let stored = results[v]
            .runs
            .iter()
            .find(|r| r.seed == line.run.seed && r.controller == line.run.controller);
        if stored != Some(&line.run)
            || results[v].variations.get(i as usize) != Some(&line.variation)
        {
            bail!(
                "{}: seed {} under {} is not what the code gives now (the file: {stored:?}; now: \
                 {:?}); rewrite it with `ballbot results --sweeps`",
                file.display(),
                line.run.seed,
                law.label(),
                line.run
            );
        }
        if seeds.last().is_none_or(|s| s.seed != line.run.seed) {
            let scenario = line.variation.apply(&definitions[v].scenario);
            seeds.push(SeedPaths {
                seed: line.run.seed,
                runs: Vec::new(),
                movers: tracks(&scenario),
            });
        }
        let replanned = SWEEPS[v].0;
        seeds.last_mut().unwrap().runs.push(PathRun { law, replanned, points });
    }
    Ok(seeds)
}

/// Each mover's centre of `scenario` every 0.1 s of its run.
fn tracks(scenario: &Scenario) -> Vec<Vec<(f64, f64)>> {
    let Some(config) = &scenario.planner else { return Vec::new() };
    let steps = (scenario.duration_s / 0.1).round() as usize;
    config
        .movers
        .iter()
        .map(|m| {
            (0..=steps)
                .map(|k| m.at(k as f64 * 0.1, &config.map).centre)
                .map(|c| (c[0], c[1]))
                .collect()
        })
        .collect()
}

/// The figures of one committed sweep, named by `names` per law.
fn sweep_figures(result: &SweepResult, names: &[[&'static str; 5]; 3]) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    for (law, names) in Law::ALL.iter().zip(names) {
        let runs: Vec<&RunResult> = result
            .runs
            .iter()
            .filter(|r| r.controller == law.name())
            .map(|r| {
                r.result.as_ref().ok_or_else(|| {
                    anyhow!(
                        "seed {} under {}: {}",
                        r.seed,
                        law.label(),
                        r.error.as_deref().unwrap_or("no result")
                    )
                })
            })
            .collect::<Result<_>>()?;
        let clearances: Vec<f64> = runs
            .iter()
            .map(|r| r.min_clearance_m.ok_or_else(|| anyhow!("no clearance")))
            .collect::<Result<_>>()?;
        let clear = clearances.iter().filter(|c| **c >= 0.0).count();
        let values = [
            clear.to_string(),
            (runs.len() - clear).to_string(),
            metres(clearances.iter().copied().fold(f64::INFINITY, f64::min)),
            runs.iter().filter(|r| r.reached_goal_s.is_some()).count().to_string(),
            runs.iter().filter(|r| r.qp_fallbacks > 0).count().to_string(),
        ];
        out.extend(names.iter().copied().zip(values));
    }
    Ok(out)
}

/// What the movers paragraphs publish: their figures, and the figure of the re-run seeds'
/// paths and movers.
pub struct Published {
    /// The prose's figures.
    pub figures: Vec<Figure>,
    /// The paths and movers of the re-run seeds.
    pub plot: report::plot::Figure,
}

/// Every figure of the movers paragraphs; `movers` is `indoor_movers.toml`, `cone3` scenario 3
/// with our defaults, `sweeps` where the committed sweeps are.
pub fn figures(movers: &Scenario, cone3: &Scenario, sweeps: &SweepFiles) -> Result<Published> {
    const TILT: RunNames = [
        "movers_tilt",
        "movers_tilt_people",
        "movers_tilt_arrival",
        "movers_tilt_relaxed",
        "movers_tilt_fallbacks",
    ];
    const GUARDED: RunNames = [
        "movers_guarded",
        "movers_guarded_people",
        "movers_guarded_arrival",
        "movers_guarded_relaxed",
        "movers_guarded_fallbacks",
    ];
    const REPLAN: RunNames = [
        "movers_replan",
        "movers_replan_people",
        "movers_replan_arrival",
        "movers_replan_relaxed",
        "movers_replan_fallbacks",
    ];
    let mut out = run(TILT, &guarded(movers, SafetyMode::Tilt, false))?;
    out.extend(run(GUARDED, &guarded(movers, SafetyMode::TiltObstacles, false))?);
    out.extend(run(REPLAN, &guarded(movers, SafetyMode::TiltObstacles, true))?);

    let definitions = SWEEPS.map(|(replan, _, _)| definition(cone3, replan));
    let [a, b] =
        [0, 1].map(|v| committed(&definitions[v], &sweeps.dir.join(SWEEPS[v].1), sweeps.rewrite));
    let results = [a?, b?];
    let seeds = rerun_committed(&definitions, &results, sweeps.dir)?;
    out.extend([
        ("sweep_movers_seeds", SEEDS.to_string()),
        ("sweep_movers", MOVERS.to_string()),
        ("sweep_rerun_seeds", RERUN_SEEDS.to_string()),
    ]);
    for (v, result) in results.iter().enumerate() {
        out.extend(sweep_figures(result, &SWEPT[v])?);
    }
    let config = cone3.planner.as_ref().ok_or_else(|| anyhow!("scenario 3 has no planner"))?;
    let map = MapDrawing::new(config, None)?;
    let title = format!(
        "Scenario 3 with {MOVERS} movers, seeds 1 to {RERUN_SEEDS} of the {SEEDS}-seed sweeps, \
         [safety] filter = \"tilt+obstacles\"\nsolid: replanned online; dashed: the static plan; \
         purple: the movers"
    );
    Ok(Published { figures: out, plot: movers_paths(&map, &seeds, &title) })
}
