//! The in-loop obstacle barrier (`[safety] filter = "tilt+obstacles"`,
//! `controller::ecbf::obstacle`) on scenario 3 (`indoor_rrt_cone.toml`), in process with the
//! real plant: the planner's reference keeps the barrier, a 40 N push towards the nearest
//! obstacle at the closest approach keeps the footprint clear with it and not without, the
//! baselines keep it, and HSMC-ESO's defaults never fall back; and a filtered law served
//! across processes (`protocol::serve`, as an exec'd or attached controller is) is
//! bit-identical to the in-process run.

mod cosim_common;

use bus::samples::{EventKind, command_flags};
use cli::obstacle_push::{self, Approach, Pushed};
use controller::Law;
use controller::config::SafetyMode;
use report::RunTrace;
use sim::Scenario;
use sim::lockstep::run_in_process;
use sim::metrics::Summary;
use std::path::Path;

fn scenario_3(law: Law, filter: SafetyMode) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/indoor_rrt_cone.toml");
    let mut scenario = Scenario::load(&path).expect("scenario");
    scenario.controller.config.law = law;
    scenario.safety.filter = filter;
    scenario
}

fn run(scenario: &Scenario) -> (Summary, RunTrace) {
    let mut trace = RunTrace::new();
    let summary = run_in_process(scenario, &mut trace).expect("run");
    (summary, trace)
}

/// `h = d - n . p_F` of the reference's own flat output against each half-plane it carries.
#[test]
fn the_planners_reference_keeps_its_own_obstacle_barrier() {
    let scenario = scenario_3(Law::HsmcEso, SafetyMode::TiltObstacles);
    let mut planner = sim::stages::PlannerStage::new(&scenario).expect("plan");
    let config = scenario.planner.as_ref().unwrap();
    let nearest =
        sim::obstacles::NearestObstacles::new(&scenario.params, config.polygons().unwrap(), 0.2);
    let (mut least, mut rows) = (f64::INFINITY, 0);
    for k in 0..scenario.steps() {
        let r = planner.at_step(k);
        let (_, reference) = sim::stages::controller_inputs(&Default::default(), &r);
        let p = nearest.flat_output([r.q[0], r.q[1]], r.q[3], r.q[2]);
        for half_plane in reference.obstacles() {
            least = least.min(half_plane.margin(p));
            rows += 1;
        }
    }
    println!("the reference's flat output keeps h >= {least:.4} m over {rows} rows");
    assert!(rows > scenario.steps() as usize, "every step has obstacles near");
    // The tube (0.06 m) less l_F times the reference's tilt (<= 0.06 rad in planning) and the
    // rows' allowance for the ball's lead.
    assert!(least >= 0.06 - 0.546 * 0.06 - sim::obstacles::BALL_LEAD - 1e-6, "h = {least}");
}

/// Scenario 3 with `law` and `filter`, pushed for 0.1 s with `force` \[N\] towards the nearest
/// obstacle, the push ending at the closest approach of the run without the obstacle barrier
/// (`cli::obstacle_push`, which `ballbot results` runs for the README's figures).
fn pushed(law: Law, filter: SafetyMode, force: f64) -> Pushed {
    let (approach, _) = Approach::of_run(&scenario_3(law, SafetyMode::Tilt)).expect("run");
    println!(
        "closest approach at t = {:.3} s, clearance {:.4} m, towards {:?}",
        approach.time_s, approach.nearest.clearance_m, approach.nearest.towards
    );
    let pushed = Pushed::run(&scenario_3(law, filter), &approach, force).expect("pushed run");
    let trace = &pushed.trace;
    println!(
        "{force} N, {}: {:.3} m/s towards the obstacle {:.4} m away at the push's end; min \
         clearance {:.4} m, {} commands relaxed the obstacle rows ({} events), {} QP fallbacks",
        filter.name(),
        pushed.speed_m_s,
        pushed.clearance_m,
        pushed.summary.min_clearance_m.unwrap(),
        trace.commands_flagged(command_flags::OBSTACLE_RELAXED),
        trace.events.iter().filter(|e| e.kind == EventKind::ObstacleRelaxed as u64).count(),
        trace.commands_flagged(command_flags::QP_FALLBACK)
    );
    pushed
}

#[test]
fn a_10_n_push_towards_the_nearest_obstacle_keeps_the_footprint_clear_with_the_barrier() {
    let clearance = |filter| pushed(Law::HsmcEso, filter, 10.0).summary.min_clearance_m.unwrap();
    let (without, with) = (clearance(SafetyMode::Tilt), clearance(SafetyMode::TiltObstacles));
    assert!(with >= 0.0, "the barrier keeps the footprint clear: {with} m");
    // Without the barrier the ball touches (-0.00001 m); with it 7.9 mm stay (16 mm before the
    // rows' allowance for the ball's lead, `sim::obstacles::BALL_LEAD`, moved them out).
    assert!(with > without + 0.005, "and keeps more than without it: {with} against {without} m");
}

/// A 40 N push for 0.1 s leaves the robot at about 1 m/s towards the obstacle, 0.02 m away at
/// the push's end: no braking within the tilt bound stops that in time (`g_eff theta_max` =
/// 0.76 m/s^2 needs 0.7 m), so the filter relaxes the obstacle rows, flags the commands and logs
/// the event.
#[test]
fn a_40_n_push_is_more_than_the_barrier_can_hold_and_it_says_so() {
    let without = pushed(Law::HsmcEso, SafetyMode::Tilt, 40.0).summary;
    let with = pushed(Law::HsmcEso, SafetyMode::TiltObstacles, 40.0);
    let trace = &with.trace;
    let relaxed = trace.commands_flagged(command_flags::OBSTACLE_RELAXED);
    let events: Vec<_> =
        trace.events.iter().filter(|e| e.kind == EventKind::ObstacleRelaxed as u64).collect();
    println!(
        "min clearance {:?} without, {:?} with",
        without.min_clearance_m, with.summary.min_clearance_m
    );
    assert!(relaxed > 0 && !events.is_empty(), "{relaxed} relaxed, {} events", events.len());
    assert!(events.len() <= relaxed, "one event per stretch of relaxed commands");
    assert!(events[0].text().contains("relaxed the obstacle barrier"), "{}", events[0].text());
    assert_eq!(trace.commands_flagged(command_flags::QP_FALLBACK), 0, "the tilt rows stay hard");
    // The physics of why: at the push's end the robot is faster towards the obstacle than any
    // deceleration within the tilt bound can stop in the clearance left.
    let scenario = scenario_3(Law::HsmcEso, SafetyMode::TiltObstacles);
    let theta_max = scenario.controller.config.theta_max;
    let a_max = obstacle_push::braking_deceleration(&scenario.params, theta_max);
    let needed = obstacle_push::braking_distance(&scenario.params, theta_max, with.speed_m_s);
    println!(
        "at the push's end {:.3} m/s, {:.4} m left; braking at {a_max:.3} m/s^2 needs {needed:.3} m",
        with.speed_m_s, with.clearance_m
    );
    assert!((a_max - 7.58 * theta_max).abs() < 0.01 * theta_max, "g_eff = 7.58 m/s^2: {a_max}");
    assert!(with.speed_m_s > 0.0, "the push drives the robot towards the obstacle");
    assert!(
        needed > with.clearance_m,
        "no filter within the tilt bound could hold it: {needed} m to stop, {} m left",
        with.clearance_m
    );
}

#[test]
fn the_baselines_keep_the_footprint_clear_under_the_obstacle_barrier() {
    for law in [Law::PdEso, Law::Lqr3d] {
        let (summary, trace) = run(&scenario_3(law, SafetyMode::TiltObstacles));
        let least = summary.min_clearance_m.unwrap();
        println!(
            "{}: min clearance {least:.4} m, arrival {:?} s, {} filtered, {} relaxed",
            law.label(),
            summary.time_to_goal_s,
            trace.commands_flagged(command_flags::SAFETY_FILTERED),
            trace.commands_flagged(command_flags::OBSTACLE_RELAXED)
        );
        assert!(least >= 0.0, "{}: {least}", law.label());
        assert!(summary.time_to_goal_s.is_some(), "{} arrives", law.label());
    }
}

#[test]
fn hsmc_eso_never_falls_back_with_the_obstacle_rows() {
    for file in ["rest_to_rest.toml", "indoor_rrt_cone.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(file);
        let mut scenario = Scenario::load(&path).expect("scenario");
        scenario.safety.filter = SafetyMode::TiltObstacles;
        let (summary, trace) = run(&scenario);
        let fallbacks = trace.commands_flagged(command_flags::QP_FALLBACK);
        println!("{file}: {fallbacks} QP fallbacks, min clearance {:?}", summary.min_clearance_m);
        assert_eq!(fallbacks, 0, "{file}");
    }
}

#[test]
fn the_obstacle_filter_is_bit_identical_in_and_out_of_process() {
    let _turn = cosim_common::serial();
    let dir = cosim_common::TestDir::new("obstacles-in-and-out");
    let scenario = cosim_common::scenario_variant(&dir, "pd.toml", "indoor_rrt_cone", |t| {
        cosim_common::set(t, "controller", "law", "pd-eso");
        cosim_common::set(t, "safety", "filter", "tilt+obstacles");
    });
    let (multi, inproc) = (dir.join("multi"), dir.join("in-process"));
    let run = cosim_common::run_scenario;
    run(&scenario, &multi, &["--duration", "9"]).assert_ok("multi-process");
    run(&scenario, &inproc, &["--duration", "9", "--in-process"]).assert_ok("in process");
    let read = |d: &Path| cosim_common::Log::read(&d.join("run.mcap"));
    let (a, b) = (read(&multi), read(&inproc));
    cosim_common::assert_same_samples(&a, &b, "tilt+obstacles, multi-process vs in-process");
    let carried = a.of("/reference").iter().filter(|m| m.u64("obstacle_count").unwrap() > 0);
    assert!(carried.count() > 8000, "the references carry the nearest obstacles");
    let filtered = cosim_common::commands_flagged(&a, command_flags::SAFETY_FILTERED);
    assert!(filtered > 0, "the filter acts on PD-ESO");
    // The record: the rows that bound each command, the obstacle rows' margins.
    let commands = a.of("/command");
    let margins = commands.iter().filter(|m| m.f64s::<4>("obstacle_margin").unwrap()[0] != 0.0);
    assert!(margins.count() > 8000, "the nearest obstacle's margin is recorded");
    let rows = |m: &&recording::sample::Message| m.u64("active_rows").unwrap();
    let bound = commands.iter().filter(|m| rows(m) >> 32 != 0);
    let multipliers = bound.map(|m| m.f64s::<4>("obstacle_multiplier").unwrap());
    let bound: Vec<[f64; 4]> = multipliers.collect();
    println!("{} commands bound by obstacle rows", bound.len());
    assert!(!bound.is_empty(), "the obstacle rows bind PD-ESO on its way");
    assert!(bound.iter().all(|z| z.iter().any(|z| *z > 0.0)), "with positive multipliers");
    // And shown in the Rerun view (`ballbot replay --save`, read by the rerun CLI).
    let rrd = dir.join("run.rrd");
    let (mcap, rrd_arg) = (multi.join("run.mcap"), rrd.to_str().unwrap());
    cosim_common::run(&["replay", mcap.to_str().unwrap(), "--save", rrd_arg]).assert_ok("replay");
    let printed =
        std::process::Command::new("rerun").args(["rrd", "print", "-vvv"]).arg(&rrd).output();
    let printed = printed.expect("the rerun CLI (pip install rerun-sdk==0.36.3)");
    let text = String::from_utf8_lossy(&printed.stdout);
    for path in ["plots/safety/obstacle_margin", "plots/safety/active_rows"] {
        assert!(text.contains(path), "the Rerun view lacks {path}");
    }
}
