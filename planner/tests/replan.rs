//! Issue 32, online replanning: the receding-horizon reference of `scenarios/indoor_movers.toml`
//! keeps its footprint grown by the tracking margin off the furniture, its footprint off the two
//! people (their true discs, not the predicted ones; the second starts walking towards the
//! robot's side when it cannot stop outside the tube any more, so the tube is not kept there),
//! holds the tilt and speed limits at every control step, stays continuous, and comes to rest
//! at the goal. A person standing in the gap the static route takes makes the route rebuild
//! through another gap.

mod common;

use common::{PERIOD, plan, scenario};
use planner::PlannerConfig;
use planner::movers::{Motion, MoverSpec};
use planner::replan::{ReplanCounts, Replanner};

/// What a replanned run of `duration` seconds did: the least clearance of its reference from
/// the movers (beyond the footprint) and from the furniture (beyond the tube), its counts, and
/// its distance from the goal at the end. Asserts the tilt and speed limits and continuity at
/// every control step.
struct Replanned {
    least_mover: f64,
    least_static: f64,
    counts: ReplanCounts,
    from_goal: f64,
}

fn replanned(config: &PlannerConfig, route: &planner::Trajectory, duration: f64) -> Replanned {
    let mut replanner = Replanner::new(config, route, PERIOD).expect("a 10 Hz cycle");
    let polygons = config.polygons().unwrap();
    let steps = (duration / PERIOD) as u64;
    let (mut least_mover, mut least_static) = (f64::INFINITY, f64::INFINITY);
    let mut previous = replanner.at_step(0, PERIOD);
    for k in 1..=steps {
        let s = replanner.at_step(k, PERIOD);
        let t = s.t;
        for m in &config.movers {
            let c = m.at(t, &config.map).centre;
            let d = (s.x - c[0]).hypot(s.y - c[1]) - m.radius - config.footprint_radius;
            least_mover = least_mover.min(d);
        }
        for p in &polygons {
            least_static = least_static.min(p.distance([s.x, s.y]) - config.obstacle_clearance());
        }
        let tol = 1e-6;
        assert!(s.phi_x.abs() <= config.phi_max + tol && s.phi_y.abs() <= config.phi_max + tol);
        assert!(s.vx.abs() <= config.v_max + tol && s.vy.abs() <= config.v_max + tol);
        // Continuity: one control period moves the reference by at most v_max per axis.
        let jump = (s.x - previous.x).abs().max((s.y - previous.y).abs());
        assert!(jump <= config.v_max * PERIOD * 1.01, "step {k}: jumps {jump} m");
        previous = s;
    }
    let counts = replanner.counts();
    let end = replanner.at_step(steps, PERIOD);
    println!(
        "movers {least_mover:.4} m beyond the footprint, furniture {least_static:.4} m beyond the tube, {counts:?}, \
         end ({:.4}, {:.4})",
        end.x, end.y
    );
    let from_goal = (end.x - config.goal[0]).hypot(end.y - config.goal[1]);
    Replanned { least_mover, least_static, counts, from_goal }
}

#[test]
fn the_replanned_reference_keeps_off_the_people_and_the_furniture_and_arrives() {
    let mut config = scenario("indoor_movers.toml");
    config.replan = true;
    let route = plan(&config).trajectory;
    let run = replanned(&config, &route, 40.0);
    assert!(run.least_mover >= -1e-6, "{}", run.least_mover);
    assert!(run.least_static >= -1e-6, "{}", run.least_static);
    assert!(run.from_goal < 1e-3, "{} m from the goal", run.from_goal);
    assert!(run.counts.fallbacks <= 1, "{:?}", run.counts);
}

/// A room split by a wall across the way, with a gap at either end.
const WALL_WITH_TWO_GAPS: &str = r#"
[planner]
mode = "rrt"
start = [0.0, 0.0]
goal = [6.0, 0.0]
phi_max = 0.06
v_max = 0.3
footprint_radius = 0.2

[planner.map]
x_min = -1.0
x_max = 7.0
y_min = -3.0
y_max = 3.0

[planner.rrt]
seed = 7
max_iterations = 3000
step_size = 0.5
goal_bias = 0.1
shortcut = true
waypoint_speed = 0.15

[[planner.obstacles]]
kind = "rectangle"
center = [3.0, 0.0]
size = [0.3, 4.0]
"#;

/// A person stands in the gap the static route takes from the start (the gap is 1 m, the
/// person and the robot's clearance on both sides need 1.02 m): the local program waits in
/// front of them, its progress stalls, the route is rebuilt through the other gap, and the
/// reference arrives keeping off the person and the wall.
#[test]
fn a_person_standing_in_the_routes_gap_makes_it_rebuild_through_the_other_gap() {
    let mut config = PlannerConfig::from_scenario_toml(WALL_WITH_TWO_GAPS).expect("the room");
    let route = plan(&config).trajectory;
    let crossing = (0..)
        .map(|i| route.sample(i as f64 * 0.01))
        .find(|s| s.x >= 3.0)
        .expect("the route crosses the wall");
    assert!(crossing.y.abs() > 2.0, "the route takes a gap ({crossing:?})");
    let person =
        MoverSpec { radius: 0.25, motion: Motion::Waypoints(vec![[0.0, 3.0, crossing.y]]) };
    config.movers.push(person);
    config.replan = true;
    let run = replanned(&config, &route, 70.0);
    assert!(run.counts.rebuilds >= 1 && run.counts.rebuild_failures == 0, "{:?}", run.counts);
    assert!(run.least_mover >= -1e-6, "{}", run.least_mover);
    assert!(run.least_static >= -1e-6, "{}", run.least_static);
    assert!(run.from_goal < 1e-3, "{} m from the goal", run.from_goal);
}
