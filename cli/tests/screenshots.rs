//! `ballbot replay RUN --screenshots DIR`: a headless screenshot of each tab of the Rerun view,
//! taken by the real `rerun` viewer (0.36.3, `--headless`, Vulkan on the CPU). Each picture
//! must be 1600 x 1000, show its own tab (no two alike), and hold drawn content: many colours
//! and coloured pixels (curves, legends, the scene), which an empty tab does not have (the
//! timing tab of an in-process run, which logs no stage times and no events, is the control).
//! And the legends are clear of the curves: below each legend box, down to the end of its plot,
//! no curve is drawn (the curves start right of the legend, after the time axis' band before
//! `t = 0`). By this measure, the screenshots of scenario 3 taken before that band (commit
//! 36a46f6's `docs/screenshots`) have 17 to 1800 curve pixels below 17 of their 19 legends.

mod cosim_common;

use std::path::Path;

use cosim_common::*;
use recording::testing::{RERUN_CLI, require_tool};
use viz::layout::TABS;
use viz::screenshot::{WINDOW, file_stem, read_rgb};

/// A picture below these is blank: the share of coloured pixels (channel spread above
/// [`SPREAD`]) below the tab bar, and the number of distinct colours. The six tabs of scenario
/// 3 measure 0.5 to 1.1 % and 4900 to 14000, those of this test's 4 s run 0.19 to 0.8 % and
/// 2300 to 12400 (the timing tab least); an empty tab 0.05 % and 570.
const MIN_COLOURED: f64 = 0.001;
const MIN_COLOURS: usize = 1200;
const SPREAD: u8 = 60;

/// Rows of the tab bar and the time bar, left out of the measure (the same in every tab).
const CHROME_ROWS: [usize; 2] = [80, 40];

/// The fill of a plot's legend box and the grey of a view's title bar in Rerun 0.36.3's dark
/// theme (a plot's area is black).
const LEGEND_FILL: [u8; 3] = [33, 33, 33];
const TITLE_BAR: [u8; 3] = [13, 13, 13];

/// A legend box is at least this wide and tall \[px\] (one entry and its frame: 60 x 45); its
/// rows of plain fill (between the entries) are at most this far apart.
const MIN_LEGEND: [usize; 2] = [50, 30];
const MAX_ENTRY_ROWS: usize = 16;

/// The legend boxes `[left, right, top, bottom]` \[px\] of a picture: rectangles of
/// [`LEGEND_FILL`] whose plain rows (full width) recur every entry.
fn legend_boxes(rgb: &[u8], [w, h]: [u32; 2]) -> Vec<[usize; 4]> {
    let (w, h) = (w as usize, h as usize);
    let fill = |x: usize, y: usize| rgb[(y * w + x) * 3..][..3] == LEGEND_FILL;
    let mut boxes: Vec<[usize; 4]> = Vec::new();
    for y in CHROME_ROWS[0]..h - CHROME_ROWS[1] {
        let mut x = 0;
        while x < w {
            let start = x;
            while x < w && fill(x, y) {
                x += 1;
            }
            if x - start >= MIN_LEGEND[0] {
                let (left, right) = (start, x - 1);
                let open = boxes.iter_mut().find(|b| {
                    b[0].abs_diff(left) <= 1
                        && b[1].abs_diff(right) <= 1
                        && y - b[3] <= MAX_ENTRY_ROWS
                });
                match open {
                    Some(b) => b[3] = y,
                    None => boxes.push([left, right, y, y]),
                }
            }
            x += 1;
        }
    }
    boxes.retain(|b| b[3] - b[2] >= MIN_LEGEND[1]);
    boxes
}

/// Coloured (curve) pixels under the legend box `[left, right, top, bottom]`: in its columns,
/// from below it down to the next title bar (the end of its view) or the time panel.
fn curve_pixels_below(rgb: &[u8], [w, h]: [u32; 2], [left, right, _, bottom]: [usize; 4]) -> usize {
    let (w, h) = (w as usize, h as usize);
    let px = |x: usize, y: usize| &rgb[(y * w + x) * 3..][..3];
    let coloured = |p: &[u8]| p.iter().max().unwrap() - p.iter().min().unwrap() > SPREAD;
    let rows = (bottom + 4..h - CHROME_ROWS[1]).take_while(|&y| px(left, y) != TITLE_BAR);
    rows.map(|y| (left..=(right + 2).min(w - 1)).filter(|&x| coloured(px(x, y))).count()).sum()
}

/// The share of coloured pixels and the number of distinct colours of the views' area.
fn content(rgb: &[u8], [w, h]: [u32; 2]) -> (f64, usize) {
    let (w, h) = (w as usize, h as usize);
    let views = &rgb[CHROME_ROWS[0] * w * 3..(h - CHROME_ROWS[1]) * w * 3];
    let pixels: Vec<[u8; 3]> = views.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let spread = |p: &[u8; 3]| p.iter().max().unwrap() - p.iter().min().unwrap();
    let coloured = pixels.iter().filter(|p| spread(p) > SPREAD).count();
    let distinct: std::collections::HashSet<_> = pixels.iter().collect();
    (coloured as f64 / pixels.len() as f64, distinct.len())
}

/// `ballbot replay mcap --screenshots shots [--tabs tabs]`.
fn shoot(mcap: &Path, shots: &Path, tabs: Option<&str>) {
    let mut args = vec!["replay", mcap.to_str().unwrap(), "--screenshots", shots.to_str().unwrap()];
    args.extend(tabs.iter().flat_map(|t| ["--tabs", t]));
    run(&args).assert_ok("ballbot replay --screenshots");
}

#[test]
fn every_tab_is_shot_headless_with_its_own_content() {
    if !require_tool(RERUN_CLI, have("rerun", &["--version"])) {
        return;
    }
    let dir = TestDir::new("screenshots");
    let scenario = indoor_with_a_swap(&dir, 4.0, 2.0);
    let processes = dir.join("processes");
    run_scenario(&scenario, &processes, &[]).assert_ok("separate processes");
    let shots = dir.join("shots");
    shoot(&processes.join("run.mcap"), &shots, None);
    let mut pictures = Vec::new();
    for tab in 0..TABS.len() {
        let png = shots.join(format!("{}.png", file_stem(tab)));
        let (rgb, size) = read_rgb(&png).unwrap_or_else(|e| panic!("tab {}: {e}", TABS[tab].name));
        assert_eq!(size, WINDOW, "{}", png.display());
        let (coloured, colours) = content(&rgb, size);
        eprintln!("{}: {:.3} % coloured, {colours} colours", TABS[tab].name, 100.0 * coloured);
        assert!(coloured > MIN_COLOURED && colours > MIN_COLOURS, "{} is blank", png.display());
        let boxes = legend_boxes(&rgb, size);
        for legend in &boxes {
            let under = curve_pixels_below(&rgb, size, *legend);
            assert_eq!(under, 0, "{}: curves under the legend at {legend:?}", png.display());
        }
        // Every tab but the scene (whose one plot's legend has a single entry) shows legends.
        assert!(TABS[tab].name == "scene" || !boxes.is_empty(), "no legend in {}", png.display());
        eprintln!("{}: {} legends clear of the curves", TABS[tab].name, boxes.len());
        pictures.push(rgb);
    }
    for a in 0..pictures.len() {
        for b in a + 1..pictures.len() {
            let differ = pictures[a].iter().zip(&pictures[b]).filter(|(x, y)| x != y).count();
            assert!(
                differ > pictures[a].len() / 20,
                "tabs {} and {} look alike ({differ} bytes differ)",
                TABS[a].name,
                TABS[b].name
            );
        }
    }
    assert!(!shots.join("replay.rrd").exists(), "the replay's .rrd is removed");

    // The control: in one process there are no stage times and no events, so the timing tab
    // is empty, and the measure must say so.
    let in_process = dir.join("in_process");
    run_scenario(&scenario, &in_process, &["--in-process"]).assert_ok("in process");
    let control = dir.join("control");
    shoot(&in_process.join("run.mcap"), &control, Some("timing and events"));
    let (rgb, size) = read_rgb(&control.join("timing-and-events.png")).unwrap();
    let (coloured, colours) = content(&rgb, size);
    assert!(coloured < MIN_COLOURED && colours < MIN_COLOURS, "{coloured} {colours}");
    assert_eq!(std::fs::read_dir(&control).unwrap().count(), 1, "only the tab asked for");
}

#[test]
fn an_unknown_tab_is_refused_with_the_names_of_the_tabs() {
    let dir = TestDir::new("screenshots-bad-tab");
    let scenario = scenario_variant(&dir, "short.toml", "balance", |t| {
        t.insert("duration_s".into(), 0.2.into());
    });
    let out = dir.join("run");
    run_scenario(&scenario, &out, &["--in-process"]).assert_ok("balance");
    let mcap = out.join("run.mcap");
    let shots = dir.join("shots");
    let args = ["replay", mcap.to_str().unwrap(), "--screenshots", shots.to_str().unwrap()];
    let refused = run(&[&args[..], &["--tabs", "scene,plots"]].concat());
    assert!(!refused.status.success());
    assert!(refused.stderr.contains("no tab `plots`"), "{}", refused.stderr);
    assert!(refused.stderr.contains("tilt and barrier"), "{}", refused.stderr);
}
