//! Scenario 2: the move of scenario 1 around a 4 m x 1 m rectangle at (2, 2.5).

mod common;

use common::{PERIOD, assert_constraints, plan, scenario};
use planner::sides::Side;
use planner::{ObstacleSpec, Plan, PlannerConfig};
use std::sync::OnceLock;

fn scenario2() -> &'static (PlannerConfig, Plan) {
    static PLAN: OnceLock<(PlannerConfig, Plan)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let config = scenario("obstacle.toml");
        let plan = plan(&config);
        (config, plan)
    })
}

#[test]
fn scenario_file_is_the_papers_obstacle() {
    let (config, _) = scenario2();
    assert_eq!((config.start, config.goal), ([0.0, 0.0], [5.0, 5.0]));
    assert_eq!(
        config.obstacles,
        vec![ObstacleSpec::Rectangle { center: [2.0, 2.5], size: [4.0, 1.0] }]
    );
}

#[test]
fn collision_free_and_within_limits_at_every_sample() {
    let (config, plan) = scenario2();
    assert_constraints(config, &plan.trajectory.dense(PERIOD));
}

#[test]
fn rest_at_both_ends() {
    let (config, plan) = scenario2();
    for (t, pos) in [(0.0, config.start), (plan.duration_s, config.goal)] {
        let s = plan.trajectory.sample(t);
        assert!((s.x - pos[0]).abs() < 1e-7 && (s.y - pos[1]).abs() < 1e-7, "{s:?}");
        assert!(s.vx.abs() < 1e-7 && s.vy.abs() < 1e-7 && s.phi_x.abs() < 1e-7, "{s:?}");
    }
}

/// Both sides are planned to their own certified optimum and the faster one is kept: going round
/// the right end (x = 4) lets x run at full speed while y waits below the obstacle, which beats
/// climbing 3 m in y first and then crossing 5 m in x on the left.
#[test]
fn both_sides_are_tried_and_the_faster_is_kept() {
    let (_, plan) = scenario2();
    let sides: Vec<Side> = plan.candidates.iter().map(|c| c.side).collect();
    assert!(sides.contains(&Side::Left) && sides.contains(&Side::Right), "{sides:?}");
    let times: Vec<f64> =
        plan.candidates.iter().map(|c| c.duration_s.expect("side planned")).collect();
    let fastest = times.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(plan.duration_s, fastest);
    let right = plan.candidates.iter().find(|c| c.side == Side::Right).unwrap();
    assert_eq!(right.duration_s, Some(plan.duration_s));
    // The trajectory really passes right of (below) the obstacle.
    let samples = plan.trajectory.dense(0.05);
    let crossing = samples.iter().find(|s| s.y > 2.5).expect("reaches the obstacle's height");
    assert!(crossing.x > 4.0, "crosses y = 2.5 at x = {}", crossing.x);
    eprintln!("scenario 2: sides {:?} -> {:?} s", sides, times);
}

/// The obstacle can only cost time, and the speed bound gives a hard floor: x and y each need
/// 5 / 0.3 s, and on the right side y must still be below the obstacle (y <= 1.8) when x reaches
/// the obstacle's end (x >= 3.8), which the straight move of scenario 1 ignores.
#[test]
fn arrival_time_is_bounded_by_the_direct_move_and_the_detour() {
    let (config, plan) = scenario2();
    let direct = common::plan(&scenario("rest_to_rest.toml"));
    assert!(plan.duration_s > direct.duration_s);
    let floor = (3.8 / config.v_max) + (5.0 - 1.8 - 2.0 * config.footprint_radius) / config.v_max;
    assert!(plan.duration_s > floor, "T* = {} <= {floor}", plan.duration_s);
}

/// Each corridor iteration keeps the previous solution feasible, so the arrival time does not
/// grow (beyond the search tolerance) from one iteration to the next; and the certificate holds.
#[test]
fn corridor_iterations_never_slow_down_and_the_result_is_certified() {
    let (config, plan) = scenario2();
    let h = &plan.corridor_history_s;
    assert!(!h.is_empty());
    for w in h.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + config.tolerance), "history {h:?}");
    }
    let inf = &plan.certificate.infeasible;
    let certified = inf.status == "PrimalInfeasible" || inf.dual_bound.is_some_and(|b| b > 0.0);
    assert!(certified, "{inf:?}");
    assert!((inf.horizon_s - plan.duration_s * (1.0 - config.tolerance)).abs() < 1e-9);
}
