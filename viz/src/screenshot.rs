//! Headless screenshots of the viewer: the `rerun` viewer opens a recording (whose layout has
//! the tab to shoot active, [`crate::VizConfig::first_tab`]), takes a screenshot and quits
//! (`--screenshot-to`), headless (`--headless`: drawn offscreen with the Vulkan driver, no
//! display needed), its log level at `error` so that no notice covers the views. The viewer draws
//! at twice the window size (its pixels per point); the picture is shrunk back to [`WINDOW`].

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;
use std::process::Command;

use super::VizError;
use super::layout::TABS;
use super::mode::rerun_in_path;

/// The viewer window, in points, and the size of every screenshot \[px\].
pub const WINDOW: [u32; 2] = [1600, 1000];

/// The file name (without extension) of a tab's screenshot: its name with dashes for spaces.
pub fn file_stem(tab: usize) -> String {
    TABS[tab].name.replace(' ', "-")
}

/// Shoots the recording `rrd` as the viewer opens it (on the tab of index `tab` in [`TABS`])
/// into `png` (at [`WINDOW`]).
pub fn shoot(rrd: &Path, tab: usize, png: &Path) -> Result<(), VizError> {
    if !rerun_in_path() {
        return Err(VizError::Rerun(
            "screenshots need the `rerun` viewer in PATH (`pip install rerun-sdk==0.36.3`)".into(),
        ));
    }
    let _ = std::fs::remove_file(png);
    let [w, h] = WINDOW;
    let output = Command::new("rerun")
        .arg(rrd)
        // `--new`: a viewer of its own on a free port; a running one (port 9876) would be
        // handed the file instead and no picture taken.
        .args(["--new", "--headless", "--window-size", &format!("{w}x{h}"), "--screenshot-to"])
        .arg(png)
        .env("RUST_LOG", "error")
        .output()
        .map_err(|e| VizError::Rerun(format!("cannot start the viewer `rerun`: {e}")))?;
    // The headless viewer draws with Vulkan (Debian: mesa-vulkan-drivers, a CPU renderer).
    if !output.status.success() || !png.exists() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<_> = stderr.lines().rev().take(20).collect();
        return Err(VizError::Rerun(format!(
            "the viewer took no screenshot of tab `{}` ({}); its last words:\n{}",
            TABS[tab].name,
            output.status,
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        )));
    }
    shrink_to_window(png)
}

/// The picture's pixels as RGB rows and its size.
pub fn read_rgb(path: &Path) -> Result<(Vec<u8>, [u32; 2]), VizError> {
    let bad = |e: String| VizError::Rerun(format!("{}: {e}", path.display()));
    let file = File::open(path).map_err(|e| bad(e.to_string()))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or_else(|| bad("too large".into()))?];
    let info = reader.next_frame(&mut buf).map_err(|e| bad(e.to_string()))?;
    let channels = info.color_type.samples();
    if channels < 3 {
        return Err(bad(format!("{:?} is not a colour picture", info.color_type)));
    }
    let rgb = buf[..info.buffer_size()].chunks_exact(channels).flat_map(|px| [px[0], px[1], px[2]]);
    Ok((rgb.collect(), [info.width, info.height]))
}

/// Shrinks the picture at `path` by the whole factor that brings its width to [`WINDOW`]'s,
/// each pixel the mean of the block it replaces; saves it as RGB.
fn shrink_to_window(path: &Path) -> Result<(), VizError> {
    let (rgb, [w, h]) = read_rgb(path)?;
    let k = (w / WINDOW[0]).max(1) as usize;
    let (w, h) = (w as usize, h as usize);
    let (sw, sh) = (w / k, h / k);
    let mut small = Vec::with_capacity(sw * sh * 3);
    for y in 0..sh {
        for x in 0..sw {
            for c in 0..3 {
                let block = (0..k).flat_map(|dy| (0..k).map(move |dx| (dy, dx)));
                let sum: usize = block
                    .map(|(dy, dx)| rgb[((y * k + dy) * w + x * k + dx) * 3 + c] as usize)
                    .sum();
                small.push((sum / (k * k)) as u8);
            }
        }
    }
    let bad = |e: String| VizError::Rerun(format!("{}: {e}", path.display()));
    let file = File::create(path).map_err(|e| bad(e.to_string()))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), sw as u32, sh as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header().map_err(|e| bad(e.to_string()))?;
    writer.write_image_data(&small).map_err(|e| bad(e.to_string()))
}
