//! Scenario 3: RRT* through an indoor map, Algorithm 2, and the joint corridor trajectory.

mod common;

use common::{PERIOD, assert_constraints, plan, scenario};
use planner::algorithm2::waypoint_velocities;
use planner::rrt::{Workspace, path_length};
use planner::{Plan, PlannerConfig};
use std::sync::OnceLock;

fn scenario3() -> &'static (PlannerConfig, Plan) {
    static PLAN: OnceLock<(PlannerConfig, Plan)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let config = scenario("indoor_rrt.toml");
        let plan = plan(&config);
        (config, plan)
    })
}

#[test]
fn map_is_a_room_with_at_least_five_obstacles_between_start_and_goal() {
    let (config, _) = scenario3();
    let m = config.map;
    assert!(((m.x_max - m.x_min) - 8.0).abs() <= 1.0 && ((m.y_max - m.y_min) - 6.0).abs() <= 1.0);
    assert_eq!((config.start, config.goal), ([0.0, 0.0], [6.0, 0.0]));
    let polygons = config.polygons().unwrap();
    let between = polygons
        .iter()
        .filter(|p| {
            p.vertices().iter().all(|v| v[0] > config.start[0] && v[0] < config.goal[0] + 0.5)
        })
        .count();
    assert!(between >= 5, "{between} obstacles between start and goal");
    let straight_blocked = polygons
        .iter()
        .any(|p| p.segment_distance(config.start, config.goal) < config.footprint_radius);
    assert!(straight_blocked);
}

#[test]
fn joint_trajectory_is_collision_free_and_within_limits() {
    let (config, plan) = scenario3();
    assert_constraints(config, &plan.trajectory.dense(PERIOD));
}

#[test]
fn waypoints_are_collision_free() {
    let (config, plan) = scenario3();
    let polygons = config.polygons().unwrap();
    let ws = Workspace {
        polygons: &polygons,
        radius: config.footprint_radius,
        bounds: config.free_bounds(),
    };
    for path in [plan.raw_path.as_ref().unwrap(), plan.waypoints.as_ref().unwrap()] {
        assert_eq!((path[0], *path.last().unwrap()), (config.start, config.goal));
        assert!(path.windows(2).all(|w| ws.segment_free(w[0], w[1])));
    }
    let (raw, short) = (plan.raw_path.as_ref().unwrap(), plan.waypoints.as_ref().unwrap());
    assert!(path_length(short) <= path_length(raw) + 1e-12);
}

/// Algorithm 2 passes every waypoint with the velocity along the path, is collision-free and
/// within the limits at every sample, and each of its segments is certified.
#[test]
fn algorithm2_meets_the_waypoints_and_the_limits() {
    let (config, plan) = scenario3();
    let a2 = plan.algorithm2.as_ref().unwrap();
    let wps = plan.waypoints.as_ref().unwrap();
    let vel = waypoint_velocities(wps, config.rrt.waypoint_speed);
    let pieces = a2.trajectory.pieces();
    assert_eq!(pieces.len(), wps.len() - 1);
    assert_eq!(a2.segments.len(), pieces.len());
    for (i, piece) in pieces.iter().enumerate() {
        let s = a2.trajectory.sample(piece.start_s);
        assert!((s.x - wps[i][0]).abs() < 1e-6 && (s.y - wps[i][1]).abs() < 1e-6, "waypoint {i}");
        assert!((s.vx - vel[i][0]).abs() < 1e-6 && (s.vy - vel[i][1]).abs() < 1e-6, "waypoint {i}");
        assert!(s.phi_x.abs() < 1e-7 && s.phi_y.abs() < 1e-7);
        assert!(a2.segments[i].step_s <= config.sample_time);
    }
    assert_constraints(config, &a2.trajectory.dense(PERIOD));
}

/// Beyond the paper: the joint trajectory need not stop or slow to a fixed speed at each
/// waypoint, so it arrives sooner than Algorithm 2 through the same waypoints.
#[test]
fn joint_corridor_trajectory_beats_algorithm2() {
    let (_, plan) = scenario3();
    let a2 = plan.algorithm2.as_ref().unwrap().duration_s;
    let saved = plan.summary().time_saved_vs_algorithm2_s.unwrap();
    assert!((saved - (a2 - plan.duration_s)).abs() < 1e-12);
    assert!(saved > 0.0, "joint {} s vs Algorithm 2 {a2} s", plan.duration_s);
    eprintln!(
        "scenario 3: joint {:.3} s, Algorithm 2 {a2:.3} s, saved {saved:.3} s",
        plan.duration_s
    );
}

#[test]
fn same_scenario_same_plan() {
    let (config, plan) = scenario3();
    let again = common::plan(config);
    assert_eq!(again.waypoints, plan.waypoints);
    assert_eq!(again.duration_s, plan.duration_s);
}
