//! The figure of a movers sweep (issue 32): per seed, the room and its obstacles, the ball's
//! path under each controller with the plan replanned online (solid) and with the static plan
//! (dashed), and the tracks of that seed's movers.

use super::figures::{map_panel, map_panel_size, run_color};
use super::folder::Variant;
use super::map::MapDrawing;
use super::plot::{Figure, Line, Mark, Rgb, thin_path};
use controller::Law;

/// Points kept of each path and track.
const PATH_POINTS: usize = 1500;

/// Colour of the movers' tracks.
pub const MOVER_COLOR: Rgb = Rgb(128, 0, 160);

/// One run's path on the floor.
#[derive(Clone, Debug, PartialEq)]
pub struct PathRun {
    /// The controller.
    pub law: Law,
    /// Whether the plan was replanned online (`[planner] replan`); the static plan otherwise.
    pub replanned: bool,
    /// Ball centre `(x, y)` over the run \[m\].
    pub points: Vec<(f64, f64)>,
}

/// One seed's panel: its runs and its movers' tracks.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedPaths {
    /// The seed.
    pub seed: u64,
    /// Its runs.
    pub runs: Vec<PathRun>,
    /// Each mover's centre `(x, y)` over the run \[m\].
    pub movers: Vec<Vec<(f64, f64)>>,
}

/// The figure: one panel per seed, `title` above them.
pub fn movers_paths(map: &MapDrawing, seeds: &[SeedPaths], title: &str) -> Figure {
    let panels = seeds
        .iter()
        .map(|seed| {
            let mut panel = map_panel(map, &format!("seed {}", seed.seed));
            for (i, track) in seed.movers.iter().enumerate() {
                let label = if i == 0 { Some("movers (dot: start)".to_owned()) } else { None };
                let points = thin_path(track, PATH_POINTS);
                if let Some(&at) = points.first() {
                    panel.marks.push(Mark {
                        at,
                        color: MOVER_COLOR,
                        radius: 5,
                        text: String::new(),
                    });
                }
                panel.lines.push(Line { label, width: 1, ..Line::solid("", MOVER_COLOR, points) });
            }
            for run in &seed.runs {
                let color = run_color(Variant::of(run.law));
                let points = thin_path(&run.points, PATH_POINTS);
                panel.lines.push(if run.replanned {
                    Line::solid(format!("{} replanned", run.law.label()), color, points)
                } else {
                    Line::dashed(format!("{} static plan", run.law.label()), color, points)
                });
            }
            panel
        })
        .collect();
    Figure { title: title.to_owned(), panels, columns: 1, panel_size: map_panel_size(map) }
}
