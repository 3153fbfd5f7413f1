//! The figures of the README's "People walking through the room" and "Online replanning"
//! paragraphs: HSMC-ESO on `indoor_movers.toml` under the tilt filter alone, under
//! `"tilt+obstacles"` and with online replanning (`[planner] replan`), and the seeded sweeps of
//! scenario 3 with two random movers under `"tilt+obstacles"`, static plan against replanned,
//! beside the same seeds without movers. Three in-process runs and three sweeps of
//! [`SEEDS`] seeds.

use super::differ::{Figure, arrival_text, metres, sweep_on_all_cores};
use crate::commands::compare::with_law;
use crate::commands::sweep::{Definition, Ranges};
use anyhow::{Result, anyhow};
use bus::samples::command_flags;
use controller::Law;
use controller::config::SafetyMode;
use report::RunTrace;
use sim::Scenario;
use sim::lockstep::run_in_process;

/// Seeds of each movers sweep.
pub const SEEDS: u64 = 10;

/// Movers each sweep run adds.
const SWEEP_MOVERS: usize = 2;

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

/// The sweep of `scenario` (HSMC-ESO, no push) over [`SEEDS`] seeds with `movers` random
/// movers: each run's least clearance and whether it arrived, in seed order.
fn swept(scenario: &Scenario, movers: usize) -> Result<Vec<(f64, bool)>> {
    let definition = Definition {
        scenario: scenario.clone(),
        ranges: Ranges { push_force_max: 0.0, movers, ..Ranges::default() },
        controllers: vec![Law::HsmcEso.name().to_owned()],
        first_seed: 1,
        seeds: SEEDS,
    };
    sweep_on_all_cores(&definition)?
        .runs
        .iter()
        .map(|r| {
            let done = r.result.as_ref().ok_or_else(|| {
                anyhow!("seed {}: {}", r.seed, r.error.as_deref().unwrap_or("no result"))
            })?;
            let least = done.min_clearance_m.ok_or_else(|| anyhow!("no clearance"))?;
            Ok((least, done.time_to_goal_s.is_some()))
        })
        .collect()
}

/// Every figure of the movers paragraphs; `movers` is `indoor_movers.toml`, `cone3` scenario 3
/// with our defaults.
pub fn figures(movers: &Scenario, cone3: &Scenario) -> Result<Vec<Figure>> {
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

    let bare = swept(&guarded(cone3, SafetyMode::TiltObstacles, false), 0)?;
    let fixed = swept(&guarded(cone3, SafetyMode::TiltObstacles, false), SWEEP_MOVERS)?;
    let replanned = swept(&guarded(cone3, SafetyMode::TiltObstacles, true), SWEEP_MOVERS)?;
    let clear = |runs: &[(f64, bool)]| runs.iter().filter(|(c, _)| *c >= 0.0).count();
    let arrived = |runs: &[(f64, bool)]| runs.iter().filter(|(_, a)| *a).count();
    let least =
        |runs: &[(f64, bool)]| metres(runs.iter().map(|(c, _)| *c).fold(f64::INFINITY, f64::min));
    let closer = bare.iter().zip(&fixed).filter(|(a, b)| b.0 < a.0).count();
    out.extend([
        ("sweep_movers_seeds", SEEDS.to_string()),
        ("sweep_movers", SWEEP_MOVERS.to_string()),
        ("sweep_static_closer", closer.to_string()),
        ("sweep_static_touch", (fixed.len() - clear(&fixed)).to_string()),
        ("sweep_static_clear", clear(&fixed).to_string()),
        ("sweep_static_least", least(&fixed)),
        ("sweep_static_arrived", arrived(&fixed).to_string()),
        ("sweep_replan_clear", clear(&replanned).to_string()),
        ("sweep_replan_least", least(&replanned)),
        ("sweep_replan_arrived", arrived(&replanned).to_string()),
    ]);
    Ok(out)
}
