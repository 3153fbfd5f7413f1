//! The paper's figures from the runs' traces: trajectory on the map (Figures 5, 11, 15), output
//! responses (6, 12, 16), velocities (7, 13, 18), control inputs (8, 14, 17), the optimal against
//! a non-optimal reference (9) and the ESO's total-disturbance estimate against the truth (10).

use super::folder::{ControllerRun, Variant};
use super::map::MapDrawing;
use super::metrics::tilt;
use super::plot::{Area, Figure, Level, Line, Mark, Panel, Rgb, thin_path, thin_series};
use super::slow_reference::QuinticAlongPath;
use controller::Law;
use controller::config::BarrierForm;
use planner::geometry::Point;
use planner::{Plan, PlanMode, PlannerConfig};
use samples::PlantTruth;
use sim::Scenario;
use sim::reference::ReferenceSource;

/// Points kept per time-series line (min-max thinning keeps the peaks).
const SERIES_POINTS: usize = 3000;
/// Points kept per path on the map.
const PATH_POINTS: usize = 2000;
/// Sampling of references drawn from a plan \[s\].
const PLAN_STEP: f64 = 0.02;

/// Everything a figure may need besides the traces.
#[derive(Clone, Copy, Debug)]
pub struct Context<'a> {
    /// The scenario as run (duration possibly shortened).
    pub scenario: &'a Scenario,
    /// Where the runs' reference came from (the plan, if the scenario has a planner).
    pub source: &'a ReferenceSource,
    /// Room and obstacles.
    pub map: &'a MapDrawing,
}

impl Context<'_> {
    /// The plan of the reference, if it was planned.
    pub fn plan(&self) -> Option<&Plan> {
        self.source.planned()
    }
}

/// The colour of a run's lines: one per law, another for its run with the paper's cone when
/// the report compares barrier forms.
pub fn run_color(variant: Variant) -> Rgb {
    match (variant.law, variant.barrier == Some(BarrierForm::Paper)) {
        (Law::HsmcEso, false) => Rgb(31, 119, 180),
        (Law::PdEso, false) => Rgb(255, 127, 14),
        (Law::Lqr3d, false) => Rgb(44, 160, 44),
        (Law::HsmcEso, true) => Rgb(148, 103, 189),
        (Law::PdEso, true) => Rgb(140, 86, 75),
        (Law::Lqr3d, true) => Rgb(227, 119, 194),
    }
}

/// A run's labelled line in its colour.
fn run_line(run: &ControllerRun, points: Vec<(f64, f64)>) -> Line {
    Line::solid(run.variant.label(), run_color(run.variant), points)
}

/// The paper's figure numbers of this scenario's trajectory, outputs, velocities and inputs.
fn paper_numbers(scenario: &Scenario) -> Option<[u32; 4]> {
    match scenario.planner.as_ref()?.mode {
        PlanMode::Direct => Some([5, 6, 7, 8]),
        PlanMode::Obstacle => Some([11, 12, 13, 14]),
        PlanMode::Rrt => Some([15, 16, 18, 17]),
    }
}

fn titled(number: Option<u32>, what: &str, scenario: &Scenario) -> String {
    match number {
        Some(n) => format!("{what}, scenario {} (cf. paper Fig. {n})", scenario.name),
        None => format!("{what}, scenario {}", scenario.name),
    }
}

/// Every figure of the report with its file stem.
pub fn all(ctx: &Context, runs: &[ControllerRun]) -> Vec<(&'static str, Figure)> {
    let mut out = vec![
        ("trajectory", trajectory(ctx, runs)),
        ("outputs", outputs(ctx, runs)),
        ("velocities", velocities(ctx, runs)),
        ("inputs", inputs(ctx, runs)),
    ];
    if let Some(figure) = reference_comparison(ctx) {
        out.push(("reference_comparison", figure));
    }
    if let Some(figure) = disturbance(ctx, runs) {
        out.push(("disturbance", figure));
    }
    out
}

fn truth_series(run: &ControllerRun, f: impl Fn(&PlantTruth) -> f64) -> Vec<(f64, f64)> {
    let points: Vec<(f64, f64)> =
        run.trace.truth.iter().map(|t| (t.header.sim_time, f(t))).collect();
    thin_series(&points, SERIES_POINTS)
}

/// One line per run of a quantity of the truth.
fn run_lines(runs: &[ControllerRun], f: impl Fn(&PlantTruth) -> f64) -> Vec<Line> {
    runs.iter().map(|run| run_line(run, truth_series(run, &f))).collect()
}

/// The reference's line of one quantity (the same for every run: taken from the first).
fn reference_line(runs: &[ControllerRun], f: impl Fn(&samples::Reference) -> f64) -> Option<Line> {
    let run = runs.first()?;
    let points: Vec<(f64, f64)> =
        run.trace.reference.iter().map(|r| (r.header.sim_time, f(r))).collect();
    Some(Line::dashed("reference", Rgb::BLACK, thin_series(&points, SERIES_POINTS)))
}

fn time_panel(title: &str, y_label: &str) -> Panel {
    Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        ..Panel::default()
    }
}

fn bound_pair(value: f64, label: &str) -> [Level; 2] {
    [
        Level { y: value, label: Some(label.to_string()), color: Rgb::RED },
        Level { y: -value, label: None, color: Rgb::RED },
    ]
}

/// A floor panel titled `title` with `map`'s room and its obstacles, as written (grey) and
/// inflated by the footprint radius (red), in metres with equal aspect.
pub fn map_panel(map: &MapDrawing, title: &str) -> Panel {
    let mut panel = Panel {
        title: title.into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        equal_aspect: true,
        ..Panel::default()
    };
    if let Some(b) = map.bounds {
        let room = vec![
            (b.x_min, b.y_min),
            (b.x_max, b.y_min),
            (b.x_max, b.y_max),
            (b.x_min, b.y_max),
            (b.x_min, b.y_min),
        ];
        panel.lines.push(Line { label: None, width: 3, ..Line::solid("", Rgb::BLACK, room) });
        panel.x_range = Some((b.x_min - 0.2, b.x_max + 0.2));
        panel.y_range = Some((b.y_min - 0.2, b.y_max + 0.2));
    }
    let to_tuples = |pts: &[[f64; 2]]| pts.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    let styles = [
        (&map.inflated, Rgb(240, 170, 160), 0.45, Rgb(210, 90, 80)),
        (&map.obstacles, Rgb(110, 110, 110), 0.9, Rgb(50, 50, 50)),
    ];
    for (polygons, fill, opacity, outline) in styles {
        for poly in polygons {
            panel.areas.push(Area { points: to_tuples(poly), fill, opacity, outline });
        }
    }
    panel
}

/// The figure size of a floor panel of `map`: 1000 px wide, as tall as the room's aspect.
pub fn map_panel_size(map: &MapDrawing) -> (u32, u32) {
    match map.bounds {
        Some(b) => {
            let aspect = (b.y_max - b.y_min + 0.4) / (b.x_max - b.x_min + 0.4);
            (1000, (900.0 * aspect + 120.0).clamp(400.0, 1400.0) as u32)
        }
        None => (1000, 900),
    }
}

/// Figures 5, 11, 15: the ball's path of each controller on the map, with the reference.
pub fn trajectory(ctx: &Context, runs: &[ControllerRun]) -> Figure {
    let map = ctx.map;
    let mut panel = map_panel(map, "ball position on the floor");
    let to_tuples = |pts: &[[f64; 2]]| pts.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    for edge in &map.tree_edges {
        let line =
            Line { label: None, width: 1, ..Line::solid("", Rgb(205, 215, 228), to_tuples(edge)) };
        panel.lines.push(line);
    }
    if !map.waypoints.is_empty() {
        let label = "RRT* waypoints";
        let line =
            Line { width: 1, ..Line::solid(label, Rgb(60, 118, 61), to_tuples(&map.waypoints)) };
        panel.lines.push(line);
        for &p in &map.waypoints {
            panel.marks.push(Mark {
                at: (p[0], p[1]),
                color: Rgb(60, 118, 61),
                radius: 3,
                text: String::new(),
            });
        }
    }
    for run in runs {
        let points: Vec<(f64, f64)> = run.trace.truth.iter().map(|t| (t.q[0], t.q[1])).collect();
        panel.lines.push(run_line(run, thin_path(&points, PATH_POINTS)));
    }
    if let Some(run) = runs.first() {
        let points: Vec<(f64, f64)> =
            run.trace.reference.iter().map(|r| (r.q[0], r.q[1])).collect();
        panel.lines.push(Line::dashed("reference", Rgb::BLACK, thin_path(&points, PATH_POINTS)));
    }
    if let Some([start, goal]) = map.start_goal {
        panel.marks.push(Mark {
            at: (start[0], start[1]),
            color: Rgb(2, 117, 216),
            radius: 6,
            text: " start".into(),
        });
        panel.marks.push(Mark {
            at: (goal[0], goal[1]),
            color: Rgb(217, 83, 79),
            radius: 6,
            text: " goal".into(),
        });
    }
    let size = map_panel_size(map);
    let number = paper_numbers(ctx.scenario).map(|n| n[0]);
    let mut title = titled(number, "Trajectory on the map", ctx.scenario);
    if !map.obstacles.is_empty() {
        title.push_str("\ngrey: obstacles; red: inflated by the footprint radius");
    }
    Figure { title, panels: vec![panel], columns: 1, panel_size: size }
}

/// Figures 6, 12, 16: each output against the reference, and the tilt against its bound.
pub fn outputs(ctx: &Context, runs: &[ControllerRun]) -> Figure {
    let bound = ctx.scenario.controller.config.theta_max;
    let bound_label = format!("tilt bound ±{bound} rad");
    let names = [
        ("x", "x [m]"),
        ("y", "y [m]"),
        ("phi_x", "phi_x [rad]"),
        ("phi_y", "phi_y [rad]"),
        ("phi_z", "phi_z [rad]"),
    ];
    let mut panels: Vec<Panel> = names
        .iter()
        .enumerate()
        .map(|(i, (name, unit))| {
            let mut p = time_panel(name, unit);
            p.lines = run_lines(runs, |t| t.q[i]);
            p.lines.extend(reference_line(runs, |r| r.q[i]));
            if i == 2 || i == 3 {
                p.levels.extend(bound_pair(bound, &bound_label));
            }
            p
        })
        .collect();
    let mut tilt_panel = time_panel("tilt from vertical sqrt(phi_x^2 + phi_y^2)", "tilt [rad]");
    tilt_panel.lines = run_lines(runs, |t| tilt(&t.q));
    tilt_panel.levels.push(Level {
        y: bound,
        label: Some(format!("tilt bound {bound} rad")),
        color: Rgb::RED,
    });
    panels.push(tilt_panel);
    let number = paper_numbers(ctx.scenario).map(|n| n[1]);
    Figure {
        title: titled(number, "Output responses against the reference", ctx.scenario),
        panels,
        columns: 2,
        panel_size: (720, 330),
    }
}

/// Figures 7, 13, 18: velocities against the reference's.
pub fn velocities(ctx: &Context, runs: &[ControllerRun]) -> Figure {
    let v_max = ctx.scenario.planner.as_ref().map(|p| p.v_max);
    let names = [
        ("x'", "x' [m/s]"),
        ("y'", "y' [m/s]"),
        ("phi_x'", "phi_x' [rad/s]"),
        ("phi_y'", "phi_y' [rad/s]"),
        ("phi_z'", "phi_z' [rad/s]"),
    ];
    let panels = names
        .iter()
        .enumerate()
        .map(|(i, (name, unit))| {
            let mut p = time_panel(name, unit);
            p.lines = run_lines(runs, |t| t.dq[i]);
            p.lines.extend(reference_line(runs, |r| r.dq[i]));
            if let (Some(v), true) = (v_max, i < 2) {
                p.levels.extend(bound_pair(v, &format!("v_max ±{v} m/s")));
            }
            p
        })
        .collect();
    let number = paper_numbers(ctx.scenario).map(|n| n[2]);
    Figure {
        title: titled(number, "Velocities against the reference", ctx.scenario),
        panels,
        columns: 2,
        panel_size: (720, 330),
    }
}

/// Figures 8, 14, 17: the wheel torques applied and the virtual torques commanded.
pub fn inputs(ctx: &Context, runs: &[ControllerRun]) -> Figure {
    let tau_max = ctx.scenario.controller.config.tau_max;
    let mut panels = Vec::new();
    for i in 0..3 {
        let mut p = time_panel(&format!("wheel torque tau_{} (applied)", i + 1), "torque [N m]");
        p.lines = run_lines(runs, |t| t.tau[i]);
        let peak = runs
            .iter()
            .flat_map(|r| r.trace.truth.iter().map(move |t| t.tau[i].abs()))
            .fold(0.0, f64::max);
        if peak > 0.5 * tau_max {
            p.levels.extend(bound_pair(tau_max, &format!("torque limit ±{tau_max} N m")));
        }
        panels.push(p);
    }
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let mut p = time_panel(&format!("virtual torque tau_{axis} (commanded)"), "torque [N m]");
        for run in runs {
            let points: Vec<(f64, f64)> =
                run.trace.command.iter().map(|c| (c.header.sim_time, c.tau_v[i])).collect();
            p.lines.push(run_line(run, thin_series(&points, SERIES_POINTS)));
        }
        panels.push(p);
    }
    let number = paper_numbers(ctx.scenario).map(|n| n[3]);
    Figure {
        title: titled(number, "Control inputs", ctx.scenario),
        panels,
        columns: 2,
        panel_size: (720, 330),
    }
}

/// The polyline the non-optimal reference of Figure 9 follows, and its name: the straight line
/// (no obstacles), the fastest side's polyline round the obstacles, or the RRT* waypoints.
fn comparison_path(plan: &Plan, config: &PlannerConfig) -> (Vec<Point>, &'static str) {
    match plan.mode {
        PlanMode::Direct => (vec![config.start, config.goal], "the straight line"),
        PlanMode::Obstacle => {
            let fastest = plan
                .candidates
                .iter()
                .filter_map(|c| c.duration_s.map(|d| (d, &c.path)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match fastest {
                Some((_, path)) => (path.clone(), "the polyline round the obstacles"),
                None => (vec![config.start, config.goal], "the straight line"),
            }
        }
        PlanMode::Rrt => match &plan.waypoints {
            Some(w) => (w.clone(), "the RRT* waypoints' polyline"),
            None => (vec![config.start, config.goal], "the straight line"),
        },
    }
}

/// Figure 9: the time-optimal reference against a non-optimal one, a quintic rest-to-rest
/// profile at the speed bound ([`QuinticAlongPath`]) along `comparison_path` (and the paper's
/// Algorithm 2 when the plan has it); `None` without a plan.
pub fn reference_comparison(ctx: &Context) -> Option<Figure> {
    let plan = ctx.plan()?;
    let config = ctx.scenario.planner.as_ref()?;
    let (path, path_name) = comparison_path(plan, config);
    let slow = QuinticAlongPath::new(&path, config.v_max)?;
    let alg2 = plan.algorithm2.as_ref();
    let end = slow.duration().max(plan.duration_s).max(alg2.map_or(0.0, |a| a.duration_s)) * 1.05;
    let times: Vec<f64> =
        (0..=(end / PLAN_STEP).ceil() as usize).map(|k| k as f64 * PLAN_STEP).collect();
    let line = |label: &str, color: Rgb, dashed: bool, f: &dyn Fn(f64) -> f64| {
        let points = times.iter().map(|&t| (t, f(t))).collect();
        if dashed { Line::dashed(label, color, points) } else { Line::solid(label, color, points) }
    };
    let fast = |t: f64| plan.trajectory.sample(t);
    let (optimal, quintic, paper) = (Rgb(31, 119, 180), Rgb(214, 39, 40), Rgb(240, 150, 40));
    let mut position = time_panel("position", "position [m]");
    let mut velocity = time_panel("velocity per axis", "velocity [m/s]");
    position.lines.push(line("x, time-optimal", optimal, false, &|t| fast(t).x));
    position.lines.push(line("y, time-optimal", optimal, true, &|t| fast(t).y));
    position.lines.push(line("x, quintic", quintic, false, &|t| slow.sample(t).0[0]));
    position.lines.push(line("y, quintic", quintic, true, &|t| slow.sample(t).0[1]));
    velocity.lines.push(line("x', time-optimal", optimal, false, &|t| fast(t).vx));
    velocity.lines.push(line("y', time-optimal", optimal, true, &|t| fast(t).vy));
    velocity.lines.push(line("x', quintic", quintic, false, &|t| slow.sample(t).1[0]));
    velocity.lines.push(line("y', quintic", quintic, true, &|t| slow.sample(t).1[1]));
    if let Some(a) = alg2 {
        let s = |t: f64| a.trajectory.sample(t);
        position.lines.push(line("x, Algorithm 2", paper, false, &|t| s(t).x));
        position.lines.push(line("y, Algorithm 2", paper, true, &|t| s(t).y));
        velocity.lines.push(line("x', Algorithm 2", paper, false, &|t| s(t).vx));
        velocity.lines.push(line("y', Algorithm 2", paper, true, &|t| s(t).vy));
    }
    velocity.levels.extend(bound_pair(config.v_max, &format!("v_max ±{} m/s", config.v_max)));
    let mut tilt_panel = time_panel("tilt of the time-optimal reference", "tilt [rad]");
    tilt_panel.lines.push(line("phi_x", optimal, false, &|t| fast(t).phi_x));
    tilt_panel.lines.push(line("phi_y", optimal, true, &|t| fast(t).phi_y));
    tilt_panel
        .levels
        .extend(bound_pair(config.phi_max, &format!("phi_max ±{} rad", config.phi_max)));
    let mut title = format!(
        "Time-optimal reference (T* = {:.2} s) against a non-optimal one, scenario {} (cf. paper \
         Fig. 9)\nnon-optimal: quintic rest-to-rest along {path_name} ({:.2} m), the shortest \
         with every axis within v_max: T = {:.2} s",
        plan.duration_s,
        ctx.scenario.name,
        slow.length(),
        slow.duration(),
    );
    if let Some(a) = alg2 {
        let line = format!(
            "\nthe paper's Algorithm 2 through the same waypoints: T = {:.2} s",
            a.duration_s
        );
        title.push_str(&line);
    }
    Some(Figure {
        title,
        panels: vec![position, velocity, tilt_panel],
        columns: 1,
        panel_size: (1300, 330),
    })
}

/// Figure 10: the ESO's total-disturbance estimates against the truth, for the HSMC-ESO run
/// (else the first run); `None` without runs.
pub fn disturbance(ctx: &Context, runs: &[ControllerRun]) -> Option<Figure> {
    let run = runs.iter().find(|r| r.variant.law == Law::HsmcEso).or(runs.first())?;
    let names = [
        ("f_x (xz plane, ball)", "f_x [m/s^2]"),
        ("f_phi_y (xz plane, tilt)", "f_phi_y [rad/s^2]"),
        ("f_y (yz plane, ball)", "f_y [m/s^2]"),
        ("f_phi_x (yz plane, tilt)", "f_phi_x [rad/s^2]"),
    ];
    let panels = names
        .iter()
        .enumerate()
        .map(|(i, (name, unit))| {
            let mut p = time_panel(name, unit);
            let estimate: Vec<(f64, f64)> =
                run.trace.estimate.iter().map(|e| (e.header.sim_time, e.disturbance[i])).collect();
            p.lines.push(Line::solid("truth", Rgb::BLACK, truth_series(run, |t| t.disturbance[i])));
            p.lines.push(Line::dashed(
                "ESO estimate",
                Rgb(214, 39, 40),
                thin_series(&estimate, SERIES_POINTS),
            ));
            p
        })
        .collect();
    let title = format!(
        "ESO total-disturbance estimate vs truth, {} run, scenario {} (cf. paper Fig. 10)",
        run.variant.label(),
        ctx.scenario.name
    );
    Some(Figure { title, panels, columns: 2, panel_size: (720, 330) })
}
