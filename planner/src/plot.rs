//! An SVG drawing of a plan: map, obstacles and their inflation, RRT* tree, waypoints, side
//! candidates and trajectories. Plain SVG text, no fonts or rendering libraries needed.

use crate::config::PlannerConfig;
use crate::geometry::{ConvexPolygon, Point};
use crate::plan::Plan;
use crate::trajectory::Trajectory;
use std::fmt::Write as _;
use std::path::Path;

/// Pixels per metre.
const SCALE: f64 = 80.0;
/// Margin around the map \[m\].
const MARGIN: f64 = 0.5;
/// Time between drawn trajectory points \[s\].
const DRAW_STEP: f64 = 0.05;

struct Canvas {
    x0: f64,
    y1: f64,
    out: String,
}

impl Canvas {
    fn px(&self, p: Point) -> (f64, f64) {
        ((p[0] - self.x0) * SCALE, (self.y1 - p[1]) * SCALE)
    }

    fn points(&self, pts: &[Point]) -> String {
        pts.iter()
            .map(|&p| {
                let (x, y) = self.px(p);
                format!("{x:.1},{y:.1}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn polygon(&mut self, pts: &[Point], style: &str) {
        let d = self.points(pts);
        let _ = writeln!(self.out, r#"<polygon points="{d}" style="{style}"/>"#);
    }

    fn polyline(&mut self, pts: &[Point], style: &str) {
        let d = self.points(pts);
        let _ = writeln!(self.out, r#"<polyline points="{d}" style="fill:none;{style}"/>"#);
    }

    fn circle(&mut self, p: Point, r_px: f64, style: &str) {
        let (x, y) = self.px(p);
        let _ =
            writeln!(self.out, r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r_px}" style="{style}"/>"#);
    }

    fn text(&mut self, p: Point, size: f64, text: &str) {
        let (x, y) = self.px(p);
        let _ = writeln!(
            self.out,
            r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="{size}">{text}</text>"#
        );
    }
}

/// The outline of `poly` inflated by `r` (straight offset edges joined by arcs).
fn rounded_outline(poly: &ConvexPolygon, r: f64) -> Vec<Point> {
    let v = poly.vertices();
    let n = v.len();
    let normal = |i: usize| {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy);
        (-dx / l).atan2(dy / l) // angle of the outward normal [dy, -dx] / l
    };
    let mut out = Vec::new();
    for (i, corner) in v.iter().enumerate() {
        let (a0, mut a1) = (normal((i + n - 1) % n), normal(i));
        while a1 < a0 {
            a1 += std::f64::consts::TAU;
        }
        for s in 0..=8 {
            let a = a0 + (a1 - a0) * s as f64 / 8.0;
            out.push([corner[0] + r * a.cos(), corner[1] + r * a.sin()]);
        }
    }
    out
}

fn trajectory_points(t: &Trajectory) -> Vec<Point> {
    t.dense(DRAW_STEP).iter().map(|s| [s.x, s.y]).collect()
}

/// The SVG text of `plan` planned from `config`.
pub fn svg(plan: &Plan, config: &PlannerConfig) -> String {
    let m = config.map;
    let (w, h) =
        ((m.x_max - m.x_min + 2.0 * MARGIN) * SCALE, (m.y_max - m.y_min + 2.0 * MARGIN) * SCALE);
    let mut c = Canvas { x0: m.x_min - MARGIN, y1: m.y_max + MARGIN, out: String::new() };
    let _ = writeln!(
        c.out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#
    );
    let _ = writeln!(c.out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let corners = |b: crate::config::MapBounds| {
        [[b.x_min, b.y_min], [b.x_max, b.y_min], [b.x_max, b.y_max], [b.x_min, b.y_max]]
    };
    c.polygon(&corners(m), "fill:none;stroke:black;stroke-width:3");
    c.polygon(&corners(config.free_bounds()), "fill:none;stroke:#999;stroke-dasharray:4 4");
    for poly in config.polygons().unwrap_or_default() {
        c.polygon(
            &rounded_outline(&poly, config.obstacle_clearance()),
            "fill:#f4c7c3;stroke:#d9534f",
        );
        c.polygon(poly.vertices(), "fill:#777;stroke:#333");
    }
    if let Some(tree) = &plan.tree {
        for (i, parent) in tree.parents.iter().enumerate() {
            if let Some(p) = parent {
                c.polyline(&[tree.nodes[*p], tree.nodes[i]], "stroke:#cfd8e3;stroke-width:0.7");
            }
        }
    }
    for cand in &plan.candidates {
        c.polyline(&cand.path, "stroke:#8a6d3b;stroke-width:1.2;stroke-dasharray:6 4");
    }
    if let Some(raw) = &plan.raw_path {
        c.polyline(raw, "stroke:#5cb85c;stroke-width:1.2;stroke-dasharray:3 3");
    }
    if let Some(wps) = &plan.waypoints {
        c.polyline(wps, "stroke:#3c763d;stroke-width:1.5");
        for &p in wps {
            c.circle(p, 4.0, "fill:#3c763d");
        }
    }
    if let Some(a2) = &plan.algorithm2 {
        c.polyline(&trajectory_points(&a2.trajectory), "stroke:#f0ad4e;stroke-width:2.5");
    }
    c.polyline(&trajectory_points(&plan.trajectory), "stroke:#0275d8;stroke-width:2.5");
    c.circle(config.start, 6.0, "fill:#0275d8");
    c.circle(config.goal, 6.0, "fill:#d9534f");
    let mut title = format!(
        "{}: T* = {:.3} s (certified to {:.2} %)",
        plan.mode.name(),
        plan.duration_s,
        100.0 * plan.certificate.tolerance
    );
    if let Some(a2) = &plan.algorithm2 {
        let _ = write!(title, "; Algorithm 2: {:.3} s", a2.duration_s);
    }
    c.text([m.x_min, m.y_max + 0.2], 14.0, &title);
    let legend = "blue: planned reference; orange: Algorithm 2; green: waypoints (dashed: raw RRT*); \
                  grey: obstacles; red: inflation";
    c.text([m.x_min, m.y_min - 0.35], 11.0, legend);
    c.out.push_str("</svg>\n");
    c.out
}

/// Writes [`svg`] of `plan` to `path`.
pub fn write_svg(plan: &Plan, config: &PlannerConfig, path: &Path) -> std::io::Result<()> {
    std::fs::write(path, svg(plan, config))
}
