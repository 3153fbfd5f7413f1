//! Room for the legends: each plot's time axis starts a band before `t = 0`, as wide as its
//! legend (top left, [`crate::blueprint`]) in the window the layout is drawn for
//! ([`WINDOW`], 1600 x 1000), so that the legend sits over empty plot and covers no curve.
//! Rerun 0.36.3 draws a legend only inside its plot; the band is the empty part of the plot.

use super::layout::shows;
use super::screenshot::WINDOW;
use super::series::SERIES;

/// A legend's width besides its text: the colour dot, the padding and the frame \[pt\]
/// (Rerun 0.36.3 at 1600 x 1000: 94 pt for 10 characters, 145 pt for 20).
const LEGEND_FRAME: f64 = 36.0;

/// Width of one character of a legend label, rounded up \[pt\].
const CHAR_WIDTH: f64 = 6.0;

/// Space left of the legend (its inset) and right of it before the first sample \[pt\].
const LEGEND_MARGINS: f64 = 16.0;

/// Width of the value labels left of a plot's area, the widest (`-0.05`, `0.009`) \[pt\].
const VALUE_LABELS: f64 = 50.0;

/// The series' names a plot with these `contents` shows in its legend.
pub fn labels(contents: &[&str]) -> impl Iterator<Item = &'static str> {
    SERIES
        .iter()
        .filter(|(path, _)| shows(contents, path))
        .flat_map(|(_, names)| names.iter().copied())
}

/// The width of the legend of a plot with these `contents` \[pt\].
pub fn legend_width(contents: &[&str]) -> f64 {
    let chars = labels(contents).map(|l| l.chars().count()).max().unwrap_or(0);
    LEGEND_FRAME + CHAR_WIDTH * chars as f64
}

/// The share of a plot's area its legend band takes, for a plot with these `contents`, one of
/// `views_in_row` side by side across [`WINDOW`].
pub fn band_share(contents: &[&str], views_in_row: usize) -> f64 {
    let area = f64::from(WINDOW[0]) / views_in_row.max(1) as f64 - VALUE_LABELS;
    ((legend_width(contents) + LEGEND_MARGINS) / area).min(0.5)
}

/// The time axis `[start, end]` \[s\] of such a plot over a run of `duration` s: from the band
/// before `t = 0` to the end of the run.
pub fn time_axis(contents: &[&str], views_in_row: usize, duration: f64) -> [f64; 2] {
    let share = band_share(contents, views_in_row);
    [-duration * share / (1.0 - share), duration]
}
