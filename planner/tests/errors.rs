//! Bad input gives a clear error naming what is wrong, never a panic.

use model::Params;
use planner::config::ConfigError;
use planner::geometry::PolygonError;
use planner::{ObstacleSpec, PlanError, PlanMode, PlannerConfig};

fn base() -> PlannerConfig {
    let path = format!("{}/../scenarios/obstacle.toml", env!("CARGO_MANIFEST_DIR"));
    PlannerConfig::from_scenario_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn plan_err(config: &PlannerConfig) -> PlanError {
    match planner::plan(config, &Params::default(), 0.001) {
        Err(e) => e,
        Ok(p) => panic!("planned in {} s", p.duration_s),
    }
}

#[test]
fn zero_or_negative_limits_are_rejected() {
    for (field, set) in [
        ("v_max", (|c: &mut PlannerConfig| c.v_max = 0.0) as fn(&mut PlannerConfig)),
        ("v_max", |c| c.v_max = -0.3),
        ("phi_max", |c| c.phi_max = 0.0),
        ("phi_max", |c| c.phi_max = f64::NAN),
        ("sample_time", |c| c.sample_time = 0.0),
        ("tolerance", |c| c.tolerance = 0.0),
        ("samples", |c| c.samples = 2),
        ("footprint_radius", |c| c.footprint_radius = -0.1),
        ("rrt.goal_bias", |c| c.rrt.goal_bias = 1.0),
        ("rrt.step_size", |c| c.rrt.step_size = 0.0),
    ] {
        let mut c = base();
        set(&mut c);
        let e = plan_err(&c);
        assert!(
            matches!(&e, PlanError::Config(ConfigError::Invalid { field: f, .. }) if *f == field),
            "{field}: {e}"
        );
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn start_or_goal_outside_the_map() {
    let mut c = base();
    c.start = [-0.9, 0.0]; // inside the map but within the footprint radius of its wall
    let e = plan_err(&c);
    assert!(matches!(e, PlanError::Config(ConfigError::OutsideMap { which: "start", .. })), "{e}");
    let mut c = base();
    c.goal = [5.0, 60.0];
    let e = plan_err(&c);
    assert!(matches!(e, PlanError::Config(ConfigError::OutsideMap { which: "goal", .. })), "{e}");
    let m = c.map;
    let bounds = format!("x in [{}, {}] m, y in [{}, {}] m", m.x_min, m.x_max, m.y_min, m.y_max);
    assert!(e.to_string().contains("planner.goal = [5.0, 60.0]"), "{e}");
    assert!(e.to_string().contains(&format!("the map ({bounds})")), "the bounds readably: {e}");
    let mut c = base();
    c.map.x_max = c.map.x_min;
    let e = plan_err(&c);
    assert!(matches!(e, PlanError::Config(ConfigError::EmptyMap(_))), "{e}");
    assert!(e.to_string().contains("planner.map (x in ["), "{e}");
}

#[test]
fn start_or_goal_inside_an_inflated_obstacle() {
    let mut c = base();
    c.goal = [2.0, 2.5]; // inside the rectangle
    let e = plan_err(&c);
    assert!(
        matches!(e, PlanError::Config(ConfigError::InObstacle { which: "goal", index: 0, .. })),
        "{e}"
    );
    let mut c = base();
    c.start = [2.0, 1.9]; // 0.1 m below the rectangle: inside its 0.2 m inflation
    let e = plan_err(&c);
    assert!(
        matches!(e, PlanError::Config(ConfigError::InObstacle { which: "start", index: 0, .. })),
        "{e}"
    );
}

#[test]
fn rrt_without_a_path_in_its_budget() {
    let mut c = base();
    c.mode = PlanMode::Rrt;
    c.rrt.max_iterations = 3;
    let e = plan_err(&c);
    assert!(matches!(e, PlanError::NoPath { iterations: 3, .. }), "{e}");
}

#[test]
fn bad_obstacles_and_inconsistent_modes() {
    let mut c = base();
    c.obstacles.push(ObstacleSpec::Polygon {
        vertices: vec![[0.0, 4.0], [1.0, 4.0], [0.5, 4.2], [0.5, 5.0]],
    });
    let e = plan_err(&c);
    assert!(
        matches!(
            e,
            PlanError::Config(ConfigError::Obstacle {
                index: 1,
                source: PolygonError::NotConvex(_)
            })
        ),
        "{e}"
    );
    let mut c = base();
    c.obstacles.push(ObstacleSpec::Rectangle { center: [1.0, 1.0], size: [0.0, 1.0] });
    assert!(matches!(plan_err(&c), PlanError::Config(ConfigError::Obstacle { index: 1, .. })));
    let mut c = base();
    c.mode = PlanMode::Direct;
    assert_eq!(plan_err(&c), PlanError::Config(ConfigError::DirectWithObstacles));
    let mut c = base();
    c.start_velocity = [0.1, 0.0];
    let e = plan_err(&c);
    assert!(matches!(e, PlanError::Config(ConfigError::VelocityNeedsDirect(_))), "{e}");
    assert!(e.to_string().starts_with(&format!("planner.mode = \"{}\" plans", c.mode.name())));
    let mut c = base();
    c.mode = PlanMode::Direct;
    c.obstacles.clear();
    c.goal_velocity = [0.5, 0.0];
    assert!(matches!(plan_err(&c), PlanError::Config(ConfigError::BoundaryTooFast { .. })));
    let mut c = base();
    c.goal = c.start;
    c.obstacles.clear();
    c.mode = PlanMode::Direct;
    assert!(matches!(plan_err(&c), PlanError::Config(ConfigError::NothingToPlan(_))));
}

#[test]
fn bad_control_period_and_robot() {
    let c = base();
    assert_eq!(
        planner::plan(&c, &Params::default(), 0.0).unwrap_err(),
        PlanError::ControlPeriod(0.0)
    );
    let p = Params { m_a: -1.0, ..Params::default() };
    assert!(matches!(planner::plan(&c, &p, 0.001).unwrap_err(), PlanError::Params(_)));
}

#[test]
fn toml_errors_name_the_problem() {
    let e = PlannerConfig::from_scenario_toml("[planner]\nvmax = 0.3\n").unwrap_err();
    assert!(matches!(&e, ConfigError::Parse(m) if m.contains("vmax")), "{e}");
    let e = PlannerConfig::from_scenario_toml("[planner]\nmode = \"teleport\"\n").unwrap_err();
    assert!(e.to_string().contains("teleport"), "{e}");
    let text = "[planner]\nmode = \"obstacle\"\n[[planner.obstacles]]\nkind = \"circle\"\ncenter = [1.0, 1.0]\n";
    assert!(PlannerConfig::from_scenario_toml(text).unwrap_err().to_string().contains("circle"));
    let text = "[planner]\n[[planner.obstacles]]\nkind = \"rectangle\"\ncenter = [9.0, 9.0]\nsize = [1.0, 1.0]\nangle_deg = 3.0\n";
    assert!(PlannerConfig::from_scenario_toml(text).unwrap_err().to_string().contains("angle_deg"));
}

#[test]
fn defaults_are_the_papers_values_and_all_obstacle_kinds_parse() {
    let c = PlannerConfig::from_scenario_toml("[plant]\nanything = 1\n").unwrap();
    assert_eq!(
        (c.samples, c.phi_max, c.v_max, c.start, c.goal),
        (500, 0.1, 0.3, [0.0, 0.0], [5.0, 5.0])
    );
    let text = r#"
[planner]
mode = "obstacle"
n = 300
[[planner.obstacles]]
kind = "rectangle"
center = [2.0, 2.5]
size = [4.0, 1.0]
[[planner.obstacles]]
kind = "rotated_rectangle"
center = [6.0, 1.0]
size = [1.0, 0.5]
angle_deg = 45.0
[[planner.obstacles]]
kind = "polygon"
vertices = [[5.0, 3.0], [6.0, 3.0], [5.5, 4.0]]
"#;
    let c = PlannerConfig::from_scenario_toml(text).unwrap();
    assert_eq!(c.samples, 300);
    let polys = c.polygons().unwrap();
    assert_eq!(polys.len(), 3);
    // The rotated square's corner lies on the diagonal, sqrt(1/4 + 1/16) from its centre.
    let far =
        polys[1].vertices().iter().map(|v| (v[0] - 6.0).hypot(v[1] - 1.0)).fold(0.0, f64::max);
    assert!((far - (0.25f64 + 0.0625).sqrt()).abs() < 1e-12);
}
