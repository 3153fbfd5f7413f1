//! The figures of the README's "Obstacles in the loop" push rows and the paragraph under them:
//! HSMC-ESO on scenario 3 pushed towards the nearest obstacle at its closest approach
//! ([`crate::obstacle_push`]) with 10 N and 40 N for 0.1 s, without the obstacle barrier
//! (`[safety] filter = "tilt"`) and with it (`"tilt+obstacles"`): the least clearances, what the
//! 40 N push leaves at its end (speed towards the obstacle, clearance) and the distance braking
//! within the tilt bound needs from that speed; and the unpushed rows above them: HSMC-ESO's
//! least clearance and arrival under both filters, the baselines' least clearances under
//! `"tilt+obstacles"`. Eight in-process runs of scenario 3.

use super::differ::{Figure, arrival_text, metres};
use crate::commands::compare::with_law;
use crate::obstacle_push::{Approach, Pushed, braking_deceleration, braking_distance};
use anyhow::{Result, anyhow};
use bus::samples::{EventKind, command_flags};
use controller::Law;
use controller::config::SafetyMode;
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process};
use sim::metrics::Summary;

/// The pushes' forces \[N\] (one the barrier holds, one beyond any filter within the tilt
/// bound) and the names of their least clearances without and with the obstacle barrier.
const PUSHES: [(f64, &str, &str); 2] =
    [(10.0, "push10_without", "push10_with"), (40.0, "push40_without", "push40_with")];

/// Every figure of the push rows, for `cone3`, scenario 3 with our defaults.
pub fn figures(cone3: &Scenario) -> Result<Vec<Figure>> {
    let filtered = |filter| {
        let mut s = with_law(cone3, Law::HsmcEso);
        s.safety.filter = filter;
        s
    };
    let least = |summary: &Summary| {
        summary.min_clearance_m.map(metres).ok_or_else(|| anyhow!("scenario 3 has no obstacles"))
    };
    let (approach, bare) = Approach::of_run(&filtered(SafetyMode::Tilt))?;
    let mut out = vec![
        ("push_approach", metres(approach.nearest.clearance_m)),
        ("tilt_arrival", arrival_text(&bare)),
    ];
    let guarded = run_in_process(&filtered(SafetyMode::TiltObstacles), &mut Discard)?;
    out.extend([
        ("guarded_clearance", least(&guarded)?),
        ("guarded_arrival", arrival_text(&guarded)),
    ]);
    for (law, name) in [(Law::PdEso, "pd_guarded"), (Law::Lqr3d, "lqr_guarded")] {
        let mut baseline = with_law(cone3, law);
        baseline.safety.filter = SafetyMode::TiltObstacles;
        out.push((name, least(&run_in_process(&baseline, &mut Discard)?)?));
    }
    let mut strongest = None;
    for (force, without_name, with_name) in PUSHES {
        let without = Pushed::run(&filtered(SafetyMode::Tilt), &approach, force)?;
        let with = Pushed::run(&filtered(SafetyMode::TiltObstacles), &approach, force)?;
        out.push((without_name, least(&without.summary)?));
        out.push((with_name, least(&with.summary)?));
        strongest = Some(with);
    }
    let pushed = strongest.ok_or_else(|| anyhow!("no push"))?;
    let theta_max = cone3.controller.config.theta_max;
    let events = pushed.trace.events.iter().filter(|e| e.kind == EventKind::ObstacleRelaxed as u64);
    out.extend([
        (
            "push40_relaxed",
            pushed.trace.commands_flagged(command_flags::OBSTACLE_RELAXED).to_string(),
        ),
        ("push40_events", events.count().to_string()),
        ("push40_speed", format!("{:.2}", pushed.speed_m_s)),
        ("push40_gap", format!("{:.2}", pushed.clearance_m)),
        ("braking_tilt", format!("{:.2}", braking_deceleration(&cone3.params, theta_max))),
        (
            "braking_distance",
            format!("{:.1}", braking_distance(&cone3.params, theta_max, pushed.speed_m_s)),
        ),
    ]);
    Ok(out)
}
