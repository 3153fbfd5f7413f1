//! The planning problem as written in a scenario file's `[planner]` table, with validation.
//!
//! Defaults are the paper's values (Section 4): `N = 500`, `phi_max = 0.1 rad`,
//! `v_max = 0.3 m/s`, rest to rest. Everything else (map, footprint, RRT* budget) the paper does
//! not publish; the defaults are documented where they are defined.

use crate::geometry::{ConvexPolygon, Point, PolygonError};
use crate::movers::MoverSpec;
use serde::{Deserialize, Serialize};

/// How the planner finds the path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanMode {
    /// Straight to the goal, no obstacles (scenario 1, Algorithm 1).
    #[default]
    Direct,
    /// Around the listed obstacles; both sides of the blocking obstacles are tried and the faster
    /// taken (scenario 2).
    Obstacle,
    /// RRT* waypoints, then Algorithm 2 and the joint corridor trajectory (scenario 3).
    Rrt,
}

impl PlanMode {
    /// The name as a scenario file spells it: `direct`, `obstacle`, `rrt`.
    pub fn name(self) -> &'static str {
        match self {
            PlanMode::Direct => "direct",
            PlanMode::Obstacle => "obstacle",
            PlanMode::Rrt => "rrt",
        }
    }
}

/// The rectangular map (room); the robot's centre keeps the footprint radius from its walls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapBounds {
    /// Lowest x \[m\].
    pub x_min: f64,
    /// Highest x \[m\].
    pub x_max: f64,
    /// Lowest y \[m\].
    pub y_min: f64,
    /// Highest y \[m\].
    pub y_max: f64,
}

impl Default for MapBounds {
    /// A 10 m x 10 m square around scenario 1's move from (0, 0) to (5, 5).
    fn default() -> Self {
        Self { x_min: -2.5, x_max: 7.5, y_min: -2.5, y_max: 7.5 }
    }
}

impl std::fmt::Display for MapBounds {
    /// `x in [x_min, x_max] m, y in [y_min, y_max] m`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Self { x_min, x_max, y_min, y_max } = self;
        write!(f, "x in [{x_min}, {x_max}] m, y in [{y_min}, {y_max}] m")
    }
}

/// One obstacle as written in `[[planner.obstacles]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "ObstacleTable")]
pub enum ObstacleSpec {
    /// Axis-aligned rectangle.
    Rectangle {
        /// Centre \[m\].
        center: Point,
        /// `[width along x, height along y]` \[m\].
        size: [f64; 2],
    },
    /// Rectangle rotated counter-clockwise by `angle_deg` about its centre.
    RotatedRectangle {
        /// Centre \[m\].
        center: Point,
        /// `[width, height]` before rotation \[m\].
        size: [f64; 2],
        /// Rotation \[deg\].
        angle_deg: f64,
    },
    /// Convex polygon, vertices in either orientation.
    Polygon {
        /// Vertices \[m\].
        vertices: Vec<Point>,
    },
}

/// The kinds of [`ObstacleSpec`], as `kind` names them.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ObstacleKind {
    Rectangle,
    RotatedRectangle,
    Polygon,
}

/// An obstacle's table read key by key, so that a mistyped key is refused at its own line and
/// column (an internally tagged enum reads the whole table before it looks at `kind`, and
/// refuses it at the table); which keys a kind needs is checked after.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleTable {
    kind: ObstacleKind,
    center: Option<Point>,
    size: Option<[f64; 2]>,
    angle_deg: Option<f64>,
    vertices: Option<Vec<Point>>,
}

impl TryFrom<ObstacleTable> for ObstacleSpec {
    type Error = String;

    fn try_from(t: ObstacleTable) -> Result<Self, String> {
        let (kind, keys): (&str, &[&str]) = match t.kind {
            ObstacleKind::Rectangle => ("rectangle", &["center", "size"]),
            ObstacleKind::RotatedRectangle => {
                ("rotated_rectangle", &["center", "size", "angle_deg"])
            }
            ObstacleKind::Polygon => ("polygon", &["vertices"]),
        };
        let given = [
            ("center", t.center.is_some()),
            ("size", t.size.is_some()),
            ("angle_deg", t.angle_deg.is_some()),
            ("vertices", t.vertices.is_some()),
        ];
        let wanted = keys.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ");
        for (key, present) in given {
            if present != keys.contains(&key) {
                let what = if present { "does not take" } else { "needs" };
                return Err(format!("a {kind} obstacle {what} `{key}` (its keys: {wanted})"));
            }
        }
        match (t.kind, t.center, t.size, t.angle_deg, t.vertices) {
            (ObstacleKind::RotatedRectangle, Some(center), Some(size), Some(angle_deg), _) => {
                Ok(ObstacleSpec::RotatedRectangle { center, size, angle_deg })
            }
            (ObstacleKind::Rectangle, Some(center), Some(size), ..) => {
                Ok(ObstacleSpec::Rectangle { center, size })
            }
            (ObstacleKind::Polygon, .., Some(vertices)) => Ok(ObstacleSpec::Polygon { vertices }),
            _ => Err(format!("a {kind} obstacle's keys: {wanted}")),
        }
    }
}

impl ObstacleSpec {
    /// The obstacle's polygon (not inflated).
    pub fn polygon(&self) -> Result<ConvexPolygon, PolygonError> {
        match self {
            ObstacleSpec::Rectangle { center, size } => {
                ConvexPolygon::rectangle(*center, *size, 0.0)
            }
            ObstacleSpec::RotatedRectangle { center, size, angle_deg } => {
                if !angle_deg.is_finite() {
                    return Err(PolygonError::NotFinite(0));
                }
                ConvexPolygon::rectangle(*center, *size, angle_deg.to_radians())
            }
            ObstacleSpec::Polygon { vertices } => ConvexPolygon::new(vertices.clone()),
        }
    }
}

/// RRT* settings (`[planner.rrt]`) and Algorithm 2's waypoint speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConfig {
    /// Seed of the ChaCha8 random number generator (same seed, same tree).
    pub seed: u64,
    /// Iteration budget (samples drawn).
    pub max_iterations: usize,
    /// Longest edge added by one extension \[m\].
    pub step_size: f64,
    /// Probability of sampling the goal.
    pub goal_bias: f64,
    /// Rewiring constant `gamma` of `r = min(gamma sqrt(ln n / n), step_size)` (Karaman and
    /// Frazzoli); by default `1.1` times their bound `2 sqrt(1.5 area / pi)` for the map's area.
    pub gamma: Option<f64>,
    /// Whether to shortcut the path greedily before planning trajectories.
    pub shortcut: bool,
    /// Speed along the path at inner waypoints in Algorithm 2 \[m/s\] (the paper's `1 / k`
    /// of `v_xw = dx / (l k)`); each axis's component stays at or below `v_max`.
    pub waypoint_speed: f64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            max_iterations: 3000,
            step_size: 0.5,
            goal_bias: 0.1,
            gamma: None,
            shortcut: true,
            waypoint_speed: 0.15,
        }
    }
}

/// The planning problem (`[planner]` table of a scenario file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// How the path is found.
    pub mode: PlanMode,
    /// Start position \[m\].
    pub start: Point,
    /// Goal position \[m\].
    pub goal: Point,
    /// Velocity at the start per axis \[m/s\] (rest by default).
    pub start_velocity: Point,
    /// Velocity at the goal per axis \[m/s\] (rest by default).
    pub goal_velocity: Point,
    /// Number of samples `N` of the time grid (Eq. 94); Algorithm 1 raises it if the step
    /// would exceed `sample_time`.
    #[serde(alias = "n")]
    pub samples: usize,
    /// Tilt bound `phi_max` \[rad\] for both `phi_x` and `phi_y`.
    pub phi_max: f64,
    /// Speed bound per axis `v_max` \[m/s\].
    pub v_max: f64,
    /// Algorithm 1's sampling time `dt0` \[s\]: the longest allowed grid step. The reference is
    /// exact between knots (closed-form quartics), so this bounds the torque's step length, not
    /// the output rate, which is the control period.
    pub sample_time: f64,
    /// Relative optimality tolerance: the horizon `T* (1 - tolerance)` must be certified
    /// infeasible.
    pub tolerance: f64,
    /// Robot footprint radius \[m\] by which obstacles are inflated and walls kept away; the
    /// paper gives none, 0.2 m is about the body's half width.
    pub footprint_radius: f64,
    /// Tracking tube \[m\]: obstacles are inflated by this beyond the footprint, so that the
    /// tracked robot, which leaves its reference by the tracking error, still keeps its
    /// footprint clear of them. No built-in law admits a certified bound on the position's
    /// error (the ESO's is on the tilt), so the default 0.06 m is a measured one: more than
    /// the deepest any built-in law comes into the footprint without it over the seeded study
    /// of scenario 3 (`indoor_rrt_cone.toml`, 50 seeds, robots varied by 20 %, sensor noise),
    /// and with it every run keeps its footprint clear (`ballbot results` publishes both,
    /// `cli/tests/results.rs` asserts them).
    pub tracking_margin: f64,
    /// The map.
    pub map: MapBounds,
    /// Obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// Moving obstacles (`[[planner.movers]]`, [`crate::movers`]); the plan does not avoid
    /// them, the in-loop obstacle barrier does.
    pub movers: Vec<MoverSpec>,
    /// RRT* settings (used in [`PlanMode::Rrt`]).
    pub rrt: RrtConfig,
    /// Replan online around the movers ([`crate::replan`]): a receding-horizon program every
    /// `1 / replan_rate_hz` s of simulated time, tracking the static plan's route. Off by
    /// default, so a scenario's reference is the certified static plan unless asked.
    pub replan: bool,
    /// The receding horizon \[s\] (`replan`).
    pub replan_horizon_s: f64,
    /// Cycles per second of simulated time \[Hz\] (`replan`); a cycle must be a whole number of
    /// control periods.
    pub replan_rate_hz: f64,
}

impl Default for PlannerConfig {
    /// Scenario 1 of the paper: rest to rest from (0, 0) to (5, 5).
    fn default() -> Self {
        Self {
            mode: PlanMode::Direct,
            start: [0.0, 0.0],
            goal: [5.0, 5.0],
            start_velocity: [0.0, 0.0],
            goal_velocity: [0.0, 0.0],
            samples: 500,
            phi_max: 0.1,
            v_max: 0.3,
            sample_time: 0.05,
            tolerance: 1e-3,
            footprint_radius: 0.2,
            tracking_margin: 0.06,
            map: MapBounds::default(),
            obstacles: Vec::new(),
            movers: Vec::new(),
            rrt: RrtConfig::default(),
            replan: false,
            replan_horizon_s: 2.5,
            replan_rate_hz: 10.0,
        }
    }
}

/// Why a planner configuration was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text could not be parsed (syntax, unknown field, wrong type).
    #[error("planner configuration: {0}")]
    Parse(String),
    /// A scalar is outside its allowed range.
    #[error("planner.{field} = {value} is invalid: {rule}")]
    Invalid {
        /// Field name as written in the file.
        field: &'static str,
        /// The value found.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// The map bounds are empty or not finite (after keeping the footprint from the walls).
    #[error("planner.map ({0}) is empty once the footprint radius is kept from the walls")]
    EmptyMap(MapBounds),
    /// The start or goal is outside the map (minus the footprint radius).
    #[error("planner.{which} = {point:?} is outside the map ({map}) minus the footprint radius")]
    OutsideMap {
        /// `start` or `goal`.
        which: &'static str,
        /// The point.
        point: Point,
        /// The map.
        map: MapBounds,
    },
    /// The start or goal is inside an inflated obstacle.
    #[error(
        "planner.{which} = {point:?} is inside obstacle {index} inflated by the footprint \
         radius and the tracking margin (distance {distance:.3} m < {radius} m)"
    )]
    InObstacle {
        /// `start` or `goal`.
        which: &'static str,
        /// The point.
        point: Point,
        /// Index into `planner.obstacles`.
        index: usize,
        /// Distance from the point to the obstacle \[m\].
        distance: f64,
        /// The footprint radius and the tracking margin \[m\].
        radius: f64,
    },
    /// An obstacle is not a valid convex polygon.
    #[error("planner.obstacles[{index}]: {source}")]
    Obstacle {
        /// Index into `planner.obstacles`.
        index: usize,
        /// What is wrong with it.
        source: PolygonError,
    },
    /// A mover is invalid.
    #[error("planner.movers[{index}]: {rule}")]
    Mover {
        /// Index into `planner.movers`.
        index: usize,
        /// What is wrong with it.
        rule: String,
    },
    /// A boundary velocity exceeds `v_max` on an axis.
    #[error("planner.{which} = {velocity:?} exceeds v_max = {v_max} m/s on an axis")]
    BoundaryTooFast {
        /// `start_velocity` or `goal_velocity`.
        which: &'static str,
        /// The velocity.
        velocity: Point,
        /// The bound.
        v_max: f64,
    },
    /// Start and goal coincide at rest: there is nothing to plan.
    #[error("planner.start and planner.goal coincide ({0:?}) with the robot at rest")]
    NothingToPlan(Point),
    /// Obstacles were given but the mode ignores them.
    #[error("planner.mode = \"direct\" ignores obstacles: use \"obstacle\" or \"rrt\"")]
    DirectWithObstacles,
    /// A non-rest boundary in a mode that plans through waypoints.
    #[error(
        "planner.mode = \"{}\" plans rest to rest; start_velocity and goal_velocity must be 0",
        .0.name()
    )]
    VelocityNeedsDirect(PlanMode),
}

impl PlannerConfig {
    /// Parses the `[planner]` table of a scenario file (other tables are ignored) and validates
    /// it.
    pub fn from_scenario_toml(text: &str) -> Result<Self, ConfigError> {
        #[derive(Deserialize)]
        struct Scenario {
            #[serde(default)]
            planner: PlannerConfig,
        }
        let scenario: Scenario =
            toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        scenario.planner.validate()?;
        Ok(scenario.planner)
    }

    /// How far the planned path keeps the robot's centre from every obstacle: the footprint
    /// radius and the tracking tube \[m\].
    pub fn obstacle_clearance(&self) -> f64 {
        self.footprint_radius + self.tracking_margin
    }

    /// The obstacles' polygons (not inflated), in file order.
    pub fn polygons(&self) -> Result<Vec<ConvexPolygon>, ConfigError> {
        self.obstacles
            .iter()
            .enumerate()
            .map(|(index, o)| o.polygon().map_err(|source| ConfigError::Obstacle { index, source }))
            .collect()
    }

    /// The region the robot's centre may occupy: the map minus the footprint radius.
    pub fn free_bounds(&self) -> MapBounds {
        let r = self.footprint_radius;
        let m = self.map;
        MapBounds { x_min: m.x_min + r, x_max: m.x_max - r, y_min: m.y_min + r, y_max: m.y_max - r }
    }

    /// Checks every field; the error names the field and the rule.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("phi_max", self.phi_max),
            ("v_max", self.v_max),
            ("sample_time", self.sample_time),
            ("tolerance", self.tolerance),
            ("rrt.step_size", self.rrt.step_size),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::Invalid { field, value, rule: "must be finite and > 0" });
            }
        }
        let checks: [(&'static str, f64, bool, &'static str); 7] = [
            (
                "tracking_margin",
                self.tracking_margin,
                self.tracking_margin.is_finite() && self.tracking_margin >= 0.0,
                "must be finite and >= 0",
            ),
            ("samples", self.samples as f64, self.samples >= 8, "must be at least 8"),
            ("phi_max", self.phi_max, self.phi_max < 0.5, "small-angle flat model needs < 0.5 rad"),
            ("tolerance", self.tolerance, self.tolerance < 0.1, "must be < 0.1"),
            (
                "footprint_radius",
                self.footprint_radius,
                self.footprint_radius.is_finite() && self.footprint_radius >= 0.0,
                "must be finite and >= 0",
            ),
            (
                "rrt.goal_bias",
                self.rrt.goal_bias,
                (0.0..1.0).contains(&self.rrt.goal_bias),
                "must lie in [0, 1)",
            ),
            (
                "rrt.waypoint_speed",
                self.rrt.waypoint_speed,
                self.rrt.waypoint_speed.is_finite()
                    && self.rrt.waypoint_speed >= 0.0
                    && self.rrt.waypoint_speed <= self.v_max,
                "must lie in [0, v_max]",
            ),
        ];
        for (field, value, ok, rule) in checks {
            if !ok {
                return Err(ConfigError::Invalid { field, value, rule });
            }
        }
        if let Some(g) = self.rrt.gamma
            && !(g.is_finite() && g > 0.0)
        {
            return Err(ConfigError::Invalid { field: "rrt.gamma", value: g, rule: "must be > 0" });
        }
        let replan = [
            ("replan_horizon_s", self.replan_horizon_s, (0.5..=10.0), "must lie in [0.5, 10] s"),
            ("replan_rate_hz", self.replan_rate_hz, (1.0..=100.0), "must lie in [1, 100] Hz"),
        ];
        for (field, value, range, rule) in replan {
            if !range.contains(&value) {
                return Err(ConfigError::Invalid { field, value, rule });
            }
        }
        if self.rrt.max_iterations == 0 {
            return Err(ConfigError::Invalid {
                field: "rrt.max_iterations",
                value: 0.0,
                rule: "must be at least 1",
            });
        }
        let free = self.free_bounds();
        let finite = [free.x_min, free.x_max, free.y_min, free.y_max].iter().all(|v| v.is_finite());
        if !finite || free.x_min >= free.x_max || free.y_min >= free.y_max {
            return Err(ConfigError::EmptyMap(self.map));
        }
        for (which, velocity) in
            [("start_velocity", self.start_velocity), ("goal_velocity", self.goal_velocity)]
        {
            if velocity.iter().any(|v| !v.is_finite() || v.abs() > self.v_max) {
                return Err(ConfigError::BoundaryTooFast { which, velocity, v_max: self.v_max });
            }
        }
        let moving = self.start_velocity != [0.0, 0.0] || self.goal_velocity != [0.0, 0.0];
        if moving && self.mode != PlanMode::Direct {
            return Err(ConfigError::VelocityNeedsDirect(self.mode));
        }
        if self.start == self.goal && !moving {
            return Err(ConfigError::NothingToPlan(self.start));
        }
        if self.mode == PlanMode::Direct && !self.obstacles.is_empty() {
            return Err(ConfigError::DirectWithObstacles);
        }
        for (index, mover) in self.movers.iter().enumerate() {
            mover.check(&self.map).map_err(|rule| ConfigError::Mover { index, rule })?;
        }
        let polygons = self.polygons()?;
        for (which, point) in [("start", self.start), ("goal", self.goal)] {
            let inside = point[0].is_finite()
                && point[1].is_finite()
                && (free.x_min..=free.x_max).contains(&point[0])
                && (free.y_min..=free.y_max).contains(&point[1]);
            if !inside {
                return Err(ConfigError::OutsideMap { which, point, map: self.map });
            }
            for (index, poly) in polygons.iter().enumerate() {
                let distance = poly.distance(point);
                if distance < self.obstacle_clearance() || poly.contains(point) {
                    return Err(ConfigError::InObstacle {
                        which,
                        point,
                        index,
                        distance,
                        radius: self.obstacle_clearance(),
                    });
                }
            }
        }
        Ok(())
    }
}
