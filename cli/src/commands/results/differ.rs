//! The figures of the README's "Where we differ from the paper", computed from the code as it
//! is: the certified arrival time of scenario 1, Eq. 98 against our LQR gain, the closed-loop
//! poles of the PD-ESO's printed sign and of the HSMC, the barriers' rate and deceleration
//! bounds, and the runs and sweeps behind the prose. Each is written into the prose between
//! `<!--r:NAME-->` and `<!--/r-->` ([`super::inline`]).

use crate::commands::compare::with_law;
use crate::commands::sweep::{Definition, NOISE_STD, Ranges, SweepResult, sweep};
use anyhow::{Context, Result, anyhow};
use controller::config::BarrierForm;
use controller::ecbf::polygon::{Polygon, braking_deceleration};
use controller::hsmc::Hsmc;
use controller::lqr3d::Lqr3d;
use controller::pd::PdEso;
use controller::torque::TorqueMap;
use controller::upright::{gain_row, poles};
use controller::{ControllerConfig, Law};
use indicatif::ProgressBar;
use model::eq98::{PRINTED, agrees_to_printed_digits, truncated_to};
use model::planar::Plane;
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process};

/// One published figure: its name in the README's markers and its text.
pub type Figure = (&'static str, String);

/// A clearance in metres as the README prints it: millimetre resolution, finer when it rounds
/// to zero (a run that only grazes).
pub fn metres(v: f64) -> String {
    if v.abs() < 0.0005 { format!("{v:.5}") } else { format!("{v:.3}") }
}

/// A run's arrival as the README prints it: seconds to 0.1 s, or `no arrival`.
pub fn arrival_text(summary: &sim::metrics::Summary) -> String {
    summary.time_to_goal_s.map_or_else(|| "no arrival".to_owned(), |t| format!("{t:.1}"))
}

/// `definition` swept in process on every core, with no progress bar.
pub fn sweep_on_all_cores(definition: &Definition) -> Result<SweepResult> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    sweep(definition, threads, &ProgressBar::hidden())
}

/// Seeds of the clearance sweeps (with and without the tracking tube).
const CLEARANCE_SEEDS: u64 = 50;

/// Every figure of the section. `paper1` is scenario 1 as the paper runs it (the cone, no
/// tube), `cone1` scenario 1's cone config with our defaults, `cone3` scenario 3's.
pub fn figures(paper1: &Scenario, cone1: &Scenario, cone3: &Scenario) -> Result<Vec<Figure>> {
    let mut out = arrival(paper1)?;
    out.extend(eq98(paper1)?);
    out.extend(plane_poles(paper1)?);
    out.extend(barrier_bounds(paper1)?);
    out.extend(runs(paper1, cone1)?);
    out.extend(clearance(cone3)?);
    Ok(out)
}

/// Scenario 1's certified optimum T*, the speed bound it beats, and the non-minimum-phase
/// start of its reference: how far the ball backs up and how far the body leans meanwhile, and
/// the largest tilt of the diagonal move.
fn arrival(scenario: &Scenario) -> Result<Vec<Figure>> {
    let config = scenario.planner.as_ref().ok_or_else(|| anyhow!("scenario 1 has no planner"))?;
    let plan = planner::plan(config, &scenario.params, scenario.control_period_s)
        .context("planning scenario 1")?;
    let distance = (0..2).map(|i| (config.goal[i] - config.start[i]).abs()).fold(0.0, f64::max);
    let speed_bound = distance / config.v_max;
    let samples = plan.trajectory.dense(scenario.control_period_s);
    let tilt = |s: &planner::TrajectorySample| s.phi_x.hypot(s.phi_y);
    let back = samples
        .iter()
        .min_by(|a, b| a.x.total_cmp(&b.x))
        .ok_or_else(|| anyhow!("scenario 1's reference is empty"))?;
    let lean = samples.iter().take_while(|s| s.t <= back.t).map(tilt).fold(0.0, f64::max);
    let diagonal = samples.iter().map(tilt).fold(0.0, f64::max);
    Ok(vec![
        ("t_star", format!("{:.3}", plan.duration_s)),
        ("segments", plan.certificate.segments.to_string()),
        ("speed_bound", format!("{speed_bound:.2}")),
        ("overhead", format!("{:.2}", plan.duration_s - speed_bound)),
        ("back_up_cm", format!("{:.0}", 100.0 * (config.start[0] - back.x))),
        ("lean", format!("{lean:.3}")),
        ("diagonal_tilt", format!("{diagonal:.3}")),
    ])
}

/// Our LQR-3D gain against Eq. 98 as printed: how many entries agree to the printed digits,
/// an entry the paper truncated, the two misprints' computed values and the one genuine
/// difference.
fn eq98(scenario: &Scenario) -> Result<Vec<Figure>> {
    let weights = &scenario.controller.config.lqr;
    let k = *Lqr3d::new(&scenario.params, weights, scenario.control_period_s)?.gain();
    let entries = (0..3).flat_map(|i| (0..10).map(move |j| (i, j)));
    let agree =
        entries.clone().filter(|&(i, j)| agrees_to_printed_digits(k[(i, j)], PRINTED[i][j]));
    let truncated = entries
        .clone()
        .find(|&(i, j)| truncated_to(k[(i, j)], PRINTED[i][j]))
        .ok_or_else(|| anyhow!("no entry of Eq. 98 is our gain truncated"))?;
    let off = (k[(0, 2)] - PRINTED[0][2]).abs() / PRINTED[0][2].abs();
    Ok(vec![
        ("eq98_agree", agree.count().to_string()),
        ("eq98_entries", entries.count().to_string()),
        ("eq98_truncated", format!("{:.4}", k[truncated])),
        ("eq98_truncated_printed", format!("{}", PRINTED[truncated.0][truncated.1])),
        ("eq98_k17", format!("{:.4}", k[(1, 7)])),
        ("eq98_k12", format!("{:.4}", k[(1, 2)])),
        ("eq98_k02", format!("{:.3}", k[(0, 2)])),
        ("eq98_k02_off", format!("{:.2}", 100.0 * off)),
    ])
}

/// The upright closed-loop poles of the xz plane: the PD-ESO with the printed sign (its
/// unstable pole) and the HSMC's slowest pair (the sliding dynamics, `eta = 0`).
fn plane_poles(scenario: &Scenario) -> Result<Vec<Figure>> {
    let (params, config) = (&scenario.params, &scenario.controller.config);
    let pd = PdEso::new(&config.pd);
    let printed = -gain_row(params, Plane::Xz, |e| pd.plane_torque(Plane::Xz, e));
    let unstable = poles(params, Plane::Xz, &printed).iter().map(|p| p.0).fold(f64::MIN, f64::max);
    let gains = controller::config::HsmcGains { eta: 0.0, ..config.hsmc };
    let hsmc = Hsmc::new(params, &gains)?;
    let row = gain_row(params, Plane::Xz, |e| hsmc.plane_torque(Plane::Xz, e).unwrap_or(f64::NAN));
    let slowest = poles(params, Plane::Xz, &row)
        .into_iter()
        .max_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)))
        .ok_or_else(|| anyhow!("no poles"))?;
    Ok(vec![
        ("pd_printed_pole", format!("{unstable:+.0}")),
        ("hsmc_slowest", format!("{:.2} +- {:.2}i", slowest.0, slowest.1.abs())),
    ])
}

/// The barriers' bounds for scenario 1's robot and gains: the cone's largest rate across
/// upright (`theta_max sqrt(l1 / 2)`, Eq. 60 at `phi = 0`), the polygon's braking deceleration
/// `a`, its rate bound `sqrt(2 a c)`, its slack `l1 c` at rest, and the radius of an 8-gon.
fn barrier_bounds(scenario: &Scenario) -> Result<Vec<Figure>> {
    let config: &ControllerConfig = &scenario.controller.config;
    let [l1, _] = config.ecbf.k;
    let torque = TorqueMap::new(&scenario.params, config.tau_max);
    let a = braking_deceleration(&scenario.params, config.theta_max, &torque)?;
    let polygon = Polygon::new(config.theta_max, config.ecbf.sides as usize, a);
    let c = polygon.offset();
    let eight = Polygon::new(config.theta_max, 8, a).offset() / config.theta_max;
    Ok(vec![
        ("cone_upright_rate", format!("{:.2}", config.theta_max * (l1 / 2.0).sqrt())),
        ("sides", polygon.sides().to_string()),
        ("braking", format!("{a:.0}")),
        ("rate_bound", format!("{:.1}", (2.0 * a * c).sqrt())),
        ("slack", format!("{:.2}", l1 * c)),
        ("eight_radius", format!("{:.0}", 100.0 * eight)),
    ])
}

/// HSMC-ESO's runs the prose quotes: scenario 1 with the filter off (its tilt), and the cone
/// config with 8 sides against the default (how much later it arrives).
fn runs(paper1: &Scenario, cone1: &Scenario) -> Result<Vec<Figure>> {
    let mut unfiltered = with_law(paper1, Law::HsmcEso);
    unfiltered.controller.config.ecbf.enabled = Some(false);
    let tilt = run_in_process(&unfiltered, &mut Discard)?.max_tilt_rad;
    let arrival = |sides: u32| -> Result<f64> {
        let mut run = with_law(cone1, Law::HsmcEso);
        run.controller.config.ecbf.form = BarrierForm::Polygon;
        run.controller.config.ecbf.sides = sides;
        run_in_process(&run, &mut Discard)?
            .time_to_goal_s
            .ok_or_else(|| anyhow!("HSMC-ESO with {sides} sides does not arrive"))
    };
    let default_sides = cone1.controller.config.ecbf.sides;
    Ok(vec![
        ("unfiltered_tilt", format!("{tilt:.2}")),
        ("eight_later", format!("{:.1}", arrival(8)? - arrival(default_sides)?)),
    ])
}

/// The seeded sweeps of scenario 3 (noise, no push, robots varied) with our tracking tube and
/// without it: how many runs keep the footprint clear, each law's least clearance with the
/// tube, and how many laws clip an obstacle without it and by how much at most.
fn clearance(cone3: &Scenario) -> Result<Vec<Figure>> {
    let swept = |scenario: &Scenario| -> Result<SweepResult> {
        let definition = Definition {
            scenario: scenario.clone(),
            ranges: Ranges { push_force_max: 0.0, noise: Some(NOISE_STD), ..Ranges::default() },
            controllers: Law::ALL.iter().map(|l| l.name().to_owned()).collect(),
            first_seed: 1,
            seeds: CLEARANCE_SEEDS,
        };
        sweep_on_all_cores(&definition)
    };
    let least = |result: &SweepResult| -> Vec<(String, f64)> {
        result
            .distributions
            .iter()
            .map(|d| {
                let m = d.metrics.iter().find(|m| m.metric == "min_clearance_m");
                (d.controller.clone(), m.map_or(f64::NAN, |m| m.quantiles.min))
            })
            .collect()
    };
    let with_tube = swept(cone3)?;
    let mut bare = cone3.clone();
    if let Some(planner) = &mut bare.planner {
        planner.tracking_margin = 0.0;
    }
    let without = least(&swept(&bare)?);
    let clear = with_tube
        .runs
        .iter()
        .filter(|r| r.result.as_ref().and_then(|r| r.min_clearance_m).is_some_and(|c| c >= 0.0))
        .count();
    let each = least(&with_tube)
        .iter()
        .map(|(law, c)| format!("{c:.3} m {law}"))
        .collect::<Vec<_>>()
        .join(", ");
    let clipping = without.iter().filter(|(_, c)| *c < 0.0).count();
    let deepest = without.iter().map(|(_, c)| -c).fold(0.0, f64::max);
    Ok(vec![
        ("clearance_seeds", CLEARANCE_SEEDS.to_string()),
        ("tube", format!("{}", cone3.planner.as_ref().map_or(0.0, |p| p.tracking_margin))),
        ("tube_clear", clear.to_string()),
        ("tube_runs", with_tube.runs.len().to_string()),
        ("tube_least", each),
        ("bare_clipping", clipping.to_string()),
        ("laws", without.len().to_string()),
        ("bare_deepest", format!("{deepest:.3}")),
    ])
}
