//! Helpers shared by the planner's integration tests.
#![allow(dead_code)]

use planner::{Plan, PlannerConfig, TrajectorySample};

/// The control period the tests sample at \[s\].
pub const PERIOD: f64 = 0.001;

/// Loads `scenarios/<name>` (the `[planner]` table) from the workspace.
pub fn scenario(name: &str) -> PlannerConfig {
    let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    PlannerConfig::from_scenario_toml(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Plans `config` with the paper's robot at the test control period.
pub fn plan(config: &PlannerConfig) -> Plan {
    planner::plan(config, &model::Params::default(), PERIOD).unwrap_or_else(|e| panic!("{e}"))
}

/// Asserts every limit of the configuration on every dense sample: tilt, speed, map bounds
/// (minus the footprint) and clearance from every obstacle.
pub fn assert_constraints(config: &PlannerConfig, samples: &[TrajectorySample]) {
    // The solver meets bounds to its feasibility tolerance (1e-8 relative, scaled rows).
    let tol = 1e-6;
    let free = config.free_bounds();
    let polygons = config.polygons().unwrap();
    for s in samples {
        for (name, v, bound) in [
            ("phi_x", s.phi_x, config.phi_max),
            ("phi_y", s.phi_y, config.phi_max),
            ("vx", s.vx, config.v_max),
            ("vy", s.vy, config.v_max),
        ] {
            assert!(
                v.abs() <= bound * (1.0 + tol),
                "|{name}| = {} > {bound} at t = {}",
                v.abs(),
                s.t
            );
        }
        assert!(s.x >= free.x_min - tol && s.x <= free.x_max + tol, "x = {} at t = {}", s.x, s.t);
        assert!(s.y >= free.y_min - tol && s.y <= free.y_max + tol, "y = {} at t = {}", s.y, s.t);
        for (i, p) in polygons.iter().enumerate() {
            let d = p.distance([s.x, s.y]);
            assert!(
                d >= config.footprint_radius - tol,
                "obstacle {i} at distance {d} < {} at t = {}",
                config.footprint_radius,
                s.t
            );
        }
    }
}
