//! Figures of stacked panels (line plots, filled areas, marks, bound levels) drawn with
//! plotters and written as SVG and PNG from the same description.
//!
//! Text in the PNG needs a TrueType font: [`FONT_PATH`] (Debian package `fonts-dejavu-core`),
//! or the file named by the environment variable [`FONT_ENV`]. It is loaded once, at the first
//! figure written.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The TrueType font used for all text unless [`FONT_ENV`] names another.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// Environment variable naming a TrueType font to use instead of [`FONT_PATH`].
pub const FONT_ENV: &str = "BALLBOT_FONT";
/// The font family name the figures ask plotters for.
const FAMILY: &str = "sans-serif";

/// A figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The font could not be loaded.
    #[error("{0}")]
    Font(String),
    /// Plotters failed while drawing.
    #[error("drawing {figure}: {message}")]
    Draw {
        /// The figure's file stem.
        figure: String,
        /// What plotters said.
        message: String,
    },
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("encoding {path}: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: png::EncodingError,
    },
}

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Grey.
    pub const GREY: Rgb = Rgb(120, 120, 120);
    /// The red of bounds and limits.
    pub const RED: Rgb = Rgb(200, 30, 30);

    fn color(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// How a line is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    /// A continuous line.
    Solid,
    /// A dashed line (references, bounds).
    Dashed,
}

/// A polyline in data coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend entry; none for unlabelled lines.
    pub label: Option<String>,
    /// Colour.
    pub color: Rgb,
    /// Solid or dashed.
    pub stroke: Stroke,
    /// Width \[px\].
    pub width: u32,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

impl Line {
    /// A labelled solid line of width 2.
    pub fn solid(label: impl Into<String>, color: Rgb, points: Vec<(f64, f64)>) -> Self {
        Self { label: Some(label.into()), color, stroke: Stroke::Solid, width: 2, points }
    }

    /// A labelled dashed line of width 2.
    pub fn dashed(label: impl Into<String>, color: Rgb, points: Vec<(f64, f64)>) -> Self {
        Self { label: Some(label.into()), color, stroke: Stroke::Dashed, width: 2, points }
    }
}

/// A filled polygon in data coordinates (obstacles).
#[derive(Clone, Debug, PartialEq)]
pub struct Area {
    /// Vertices.
    pub points: Vec<(f64, f64)>,
    /// Fill colour.
    pub fill: Rgb,
    /// Fill opacity in `[0, 1]`.
    pub opacity: f64,
    /// Outline colour.
    pub outline: Rgb,
}

/// A labelled dot (start, goal, waypoints).
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// Position.
    pub at: (f64, f64),
    /// Colour.
    pub color: Rgb,
    /// Radius \[px\].
    pub radius: u32,
    /// Text beside the dot (may be empty).
    pub text: String,
}

/// A horizontal level across the whole panel (a bound), dashed.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The value.
    pub y: f64,
    /// Legend entry (give it on one level of a pair only).
    pub label: Option<String>,
    /// Colour.
    pub color: Rgb,
}

/// One chart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Horizontal axis label with its unit.
    pub x_label: String,
    /// Vertical axis label with its unit.
    pub y_label: String,
    /// Lines, drawn in order.
    pub lines: Vec<Line>,
    /// Filled polygons, drawn below the lines.
    pub areas: Vec<Area>,
    /// Dots, drawn above the lines.
    pub marks: Vec<Mark>,
    /// Horizontal levels.
    pub levels: Vec<Level>,
    /// Fixed horizontal range; the data's extent when absent.
    pub x_range: Option<(f64, f64)>,
    /// Fixed vertical range; the data's extent when absent.
    pub y_range: Option<(f64, f64)>,
    /// One metre is as long on both axes (maps).
    pub equal_aspect: bool,
}

/// A figure: panels in a grid under a title (one line of title per `\n`-separated part).
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title above all panels; `\n` starts a new line.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel \[px\].
    pub panel_size: (u32, u32),
}

/// Height of one line of the figure's title \[px\].
const TITLE_LINE: u32 = 30;
/// Font size of the figure's title.
const TITLE_FONT: f64 = 21.0;
/// Label areas of each panel \[px\]: left (y ticks and label), bottom (x ticks and label).
const Y_LABEL_AREA: u32 = 80;
const X_LABEL_AREA: u32 = 45;
/// Panel caption and margins, in total per axis \[px\] (for equal aspect ratios).
const CAPTION_AND_MARGINS: (u32, u32) = (20, 50);

impl Figure {
    /// Figure size \[px\].
    pub fn size(&self) -> (u32, u32) {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        (self.panel_size.0 * columns as u32, self.panel_size.1 * rows as u32 + self.title_height())
    }

    fn title_height(&self) -> u32 {
        TITLE_LINE * self.title.lines().count().max(1) as u32 + 10
    }

    /// Writes `<dir>/<stem>.svg` and `<dir>/<stem>.png`; returns both paths.
    pub fn write(&self, dir: &Path, stem: &str) -> Result<[PathBuf; 2], PlotError> {
        load_font()?;
        let (w, h) = self.size();
        let drawing = |message: Box<dyn Error>| PlotError::Draw {
            figure: stem.to_string(),
            message: message.to_string(),
        };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            self.draw(&root, Joins::Polyline).map_err(drawing)?;
        }
        let svg_path = dir.join(format!("{stem}.svg"));
        std::fs::write(&svg_path, svg)
            .map_err(|source| PlotError::Io { path: svg_path.clone(), source })?;

        let mut pixels = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            self.draw(&root, Joins::Segments).map_err(drawing)?;
        }
        let png_path = dir.join(format!("{stem}.png"));
        write_png(&png_path, w, h, &pixels)?;
        Ok([svg_path, png_path])
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        joins: Joins,
    ) -> Result<(), Box<dyn Error>>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (top, body) = root.split_vertically(self.title_height());
        let style = TextStyle::from((FAMILY, TITLE_FONT).into_font());
        let width = top.dim_in_pixel().0 as i32;
        for (i, line) in self.title.lines().enumerate() {
            let (w, _) = top.estimate_text_size(line, &style)?;
            let x = ((width - w as i32) / 2).max(4);
            top.draw_text(line, &style, (x, 8 + TITLE_LINE as i32 * i as i32))?;
        }
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        for (cell, panel) in body.split_evenly((rows, columns)).iter().zip(&self.panels) {
            panel.draw(cell, joins)?;
        }
        root.present()?;
        Ok(())
    }
}

impl Panel {
    fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = Extent::default();
        let mut ys = Extent::default();
        let points = self.lines.iter().flat_map(|l| l.points.iter());
        let corners = self.areas.iter().flat_map(|a| a.points.iter());
        for &(x, y) in points.chain(corners).chain(self.marks.iter().map(|m| &m.at)) {
            xs.add(x);
            ys.add(y);
        }
        for level in &self.levels {
            ys.add(level.y);
        }
        let x = self.x_range.unwrap_or_else(|| xs.padded(0.0));
        let y = self.y_range.unwrap_or_else(|| ys.padded(0.05));
        (x, y)
    }

    /// The ranges widened so that one unit has the same length on both axes in `cell`.
    fn equalised(
        &self,
        cell: (u32, u32),
        x: (f64, f64),
        y: (f64, f64),
    ) -> ((f64, f64), (f64, f64)) {
        let w = cell.0.saturating_sub(Y_LABEL_AREA + CAPTION_AND_MARGINS.0).max(1) as f64;
        let h = cell.1.saturating_sub(X_LABEL_AREA + CAPTION_AND_MARGINS.1).max(1) as f64;
        let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
        let widen = |r: (f64, f64), px: f64| {
            let mid = 0.5 * (r.0 + r.1);
            (mid - 0.5 * per_px * px, mid + 0.5 * per_px * px)
        };
        (widen(x, w), widen(y, h))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        cell: &DrawingArea<DB, Shift>,
        joins: Joins,
    ) -> Result<(), Box<dyn Error>>
    where
        DB::ErrorType: 'static,
    {
        let (mut x, mut y) = self.extent();
        if self.equal_aspect {
            (x, y) = self.equalised(cell.dim_in_pixel(), x, y);
        }
        let mut chart = ChartBuilder::on(cell)
            .caption(&self.title, (FAMILY, 17))
            .margin(10)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 14))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        let area = chart.plotting_area().clone();
        let distinct = |points: &[(f64, f64)]| distinct_pixels(points, |p| area.map_coordinate(p));
        for shape in &self.areas {
            let fill = shape.fill.color().mix(shape.opacity).filled();
            chart.draw_series(std::iter::once(Polygon::new(shape.points.clone(), fill)))?;
            let mut outline = distinct(&shape.points);
            outline.extend(outline.first().copied());
            chart.draw_series(std::iter::once(PathElement::new(outline, shape.outline.color())))?;
        }
        let mut legend = false;
        for level in &self.levels {
            let style = level.color.color().stroke_width(2);
            let series = DashedLineSeries::new(vec![(x.0, level.y), (x.1, level.y)], 8, 5, style);
            let anno = chart.draw_series(series)?;
            if let Some(label) = &level.label {
                legend = true;
                anno.label(label.as_str()).legend(move |(px, py)| {
                    DashedPathElement::new(vec![(px, py), (px + 22, py)], 5, 3, style)
                });
            }
        }
        for line in &self.lines {
            let style = line.color.color().stroke_width(line.width);
            let points = distinct(&line.points);
            match (line.stroke, &line.label) {
                (Stroke::Solid, None) => {
                    chart.draw_series(solid(points, style, joins))?;
                }
                (Stroke::Solid, Some(label)) => {
                    legend = true;
                    chart.draw_series(solid(points, style, joins))?.label(label.as_str()).legend(
                        move |(px, py)| PathElement::new(vec![(px, py), (px + 22, py)], style),
                    );
                }
                (Stroke::Dashed, None) => {
                    chart.draw_series(DashedLineSeries::new(points, 7, 4, style))?;
                }
                (Stroke::Dashed, Some(label)) => {
                    legend = true;
                    chart
                        .draw_series(DashedLineSeries::new(points, 7, 4, style))?
                        .label(label.as_str())
                        .legend(move |(px, py)| {
                            DashedPathElement::new(vec![(px, py), (px + 22, py)], 5, 3, style)
                        });
                }
            }
        }
        for mark in &self.marks {
            let color = mark.color.color();
            chart.draw_series(std::iter::once(Circle::new(
                mark.at,
                mark.radius,
                color.filled(),
            )))?;
            if !mark.text.is_empty() {
                let style = TextStyle::from((FAMILY, 14).into_font()).color(&color);
                chart.draw_series(std::iter::once(Text::new(mark.text.clone(), mark.at, style)))?;
            }
        }
        if legend {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.5))
                .label_font((FAMILY, 13))
                .draw()?;
        }
        Ok(())
    }
}

/// Smallest and largest finite value seen.
#[derive(Clone, Copy, Debug)]
struct Extent {
    lo: f64,
    hi: f64,
}

impl Default for Extent {
    fn default() -> Self {
        Self { lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }
}

impl Extent {
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    /// The range widened by `pad` of its width on each side; a flat or empty range gets a
    /// width of its own so that the axis can be drawn.
    fn padded(self, pad: f64) -> (f64, f64) {
        if self.lo > self.hi {
            return (0.0, 1.0);
        }
        let width = self.hi - self.lo;
        let floor = 1e-3 * self.lo.abs().max(self.hi.abs()).max(1e-9);
        if width <= floor {
            return (self.lo - floor, self.hi + floor);
        }
        (self.lo - pad * width, self.hi + pad * width)
    }
}

/// How solid wide lines are handed to the backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Joins {
    /// One polyline (SVG: the viewer joins the segments).
    Polyline,
    /// One path per segment (bitmap: plotters' wide-line rasteriser draws the inner corner of a
    /// sharp turn as a long spike, so segments are drawn apart and never joined).
    Segments,
}

/// The elements of a solid line through `points`.
fn solid(points: Vec<(f64, f64)>, style: ShapeStyle, joins: Joins) -> Vec<PathElement<(f64, f64)>> {
    match joins {
        Joins::Polyline => vec![PathElement::new(points, style)],
        Joins::Segments => {
            points.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)).collect()
        }
    }
}

/// `points` without those that fall on the same pixel as the point kept before them: plotters'
/// wide-line rasteriser turns a zero-length segment into a stray line to the image's corner.
fn distinct_pixels(
    points: &[(f64, f64)],
    pixel: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    let mut last = None;
    for p in points {
        let px = pixel(p);
        if last != Some(px) {
            out.push(*p);
            last = Some(px);
        }
    }
    out
}

/// At most about `max_points` points of a time series, keeping each bucket's smallest and
/// largest value (in time order) so that peaks and spikes survive.
pub fn thin_series(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let buckets = (max_points / 2).max(1);
    if points.len() <= max_points.max(2) {
        return points.to_vec();
    }
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for chunk in points.chunks(size) {
        let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1)).copied();
        let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1)).copied();
        if let (Some(lo), Some(hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out.extend(points.last().copied());
    out
}

/// Every n-th point of a path so that at most about `max_points` remain (the last kept).
pub fn thin_path(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let stride = points.len().div_ceil(max_points.max(1)).max(1);
    let mut out: Vec<(f64, f64)> = points.iter().step_by(stride).copied().collect();
    if let Some(last) = points.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

/// Loads and registers the font once per process; later calls return the first outcome.
fn load_font() -> Result<(), PlotError> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let path = std::env::var_os(FONT_ENV).map_or(PathBuf::from(FONT_PATH), PathBuf::from);
            let bytes = std::fs::read(&path).map_err(|e| {
                format!(
                    "cannot read the font {} ({e}): the figures' text needs a TrueType font; \
                     install the Debian package fonts-dejavu-core or set {FONT_ENV} to a .ttf file",
                    path.display()
                )
            })?;
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FAMILY, FontStyle::Normal, bytes)
                .map_err(|_| format!("{} is not a usable TrueType font", path.display()))
        })
        .clone()
        .map_err(PlotError::Font)
}

fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), PlotError> {
    let file = std::fs::File::create(path)
        .map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let png_error = |source| PlotError::Png { path: path.to_path_buf(), source };
    let mut writer = encoder.write_header().map_err(png_error)?;
    writer.write_image_data(rgb).map_err(png_error)?;
    writer.finish().map_err(png_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_extremes_and_the_ends() {
        let mut points: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.0)).collect();
        points[4321].1 = 7.0;
        points[777].1 = -3.0;
        let thin = thin_series(&points, 200);
        assert!(thin.len() <= 202);
        assert!(thin.contains(&(4321.0, 7.0)) && thin.contains(&(777.0, -3.0)));
        assert!(thin.windows(2).all(|w| w[0].0 <= w[1].0), "time order kept");
        assert_eq!(thin.last(), points.last());
        let path = thin_path(&points, 100);
        assert!(
            path.len() <= 101 && path.first() == points.first() && path.last() == points.last()
        );
    }

    #[test]
    fn flat_and_empty_ranges_still_have_a_width() {
        let mut e = Extent::default();
        assert_eq!(e.padded(0.05), (0.0, 1.0));
        e.add(2.0);
        let (lo, hi) = e.padded(0.05);
        assert!(lo < 2.0 && hi > 2.0);
    }
}
