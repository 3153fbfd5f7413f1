//! Issue 32, online replanning: the receding-horizon reference of `scenarios/indoor_movers.toml`
//! keeps its footprint grown by the tracking margin off the furniture, its footprint off the two
//! people (their true discs, not the predicted ones; the second starts walking towards the
//! robot's side when it cannot stop outside the tube any more, so the tube is not kept there),
//! holds the tilt and speed limits at every control step, stays continuous, and comes to rest
//! at the goal.

mod common;

use common::{PERIOD, plan, scenario};
use planner::replan::Replanner;

#[test]
fn the_replanned_reference_keeps_off_the_people_and_the_furniture_and_arrives() {
    let mut config = scenario("indoor_movers.toml");
    config.replan = true;
    let route = plan(&config).trajectory;
    let mut replanner = Replanner::new(&config, &route, PERIOD).expect("a 10 Hz cycle");
    let polygons = config.polygons().unwrap();
    let steps = (40.0 / PERIOD) as u64;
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
    assert!(least_mover >= -1e-6, "{least_mover}");
    assert!(least_static >= -1e-6, "{least_static}");
    let goal = config.goal;
    assert!((end.x - goal[0]).hypot(end.y - goal[1]) < 1e-3, "{end:?}");
    assert!(counts.fallbacks <= 1, "{counts:?}");
}
