//! `ballbot replay <run.mcap>`: the run's Rerun view rebuilt from its log, through the same
//! sink as the live view ([`viz::VizSink`]), live in the viewer or saved as `.rrd`; with
//! `--screenshots DIR`, a headless screenshot of each tab of the view ([`viz::screenshot`]).

use anyhow::{Context, Result, anyhow};
use recording::{read_metadata, read_records};
use std::path::{Path, PathBuf};
use viz::layout::TABS;
use viz::{RerunMode, SCENE_METADATA, Scene, VizConfig, VizSink, screenshot};

/// Arguments of `ballbot replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// The run's MCAP file.
    pub mcap: PathBuf,
    /// Write the view to this `.rrd` file instead of showing it.
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Rerun mode when not saving: auto, spawn, save, or `connect ADDR`.
    #[arg(long, num_args = 1..=2, value_names = ["MODE", "ADDR"], default_value = "auto")]
    pub rerun: Vec<String>,
    /// Save a screenshot of each tab of the view (1600 x 1000 PNG, `<tab name>.png`) into this
    /// folder, taken by the `rerun` viewer (inside `xvfb-run` without a display).
    #[arg(long, value_name = "DIR", conflicts_with = "save")]
    pub screenshots: Option<PathBuf>,
    /// With `--screenshots`: only these tabs (their names, comma-separated).
    #[arg(long, value_delimiter = ',', requires = "screenshots")]
    pub tabs: Vec<String>,
}

/// Runs `ballbot replay`; returns the number of messages replayed.
pub fn run(args: &ReplayArgs) -> Result<u64> {
    let (metadata, _) =
        read_metadata(&args.mcap).with_context(|| format!("reading {}", args.mcap.display()))?;
    let scene_metadata = metadata.get(SCENE_METADATA).ok_or_else(|| {
        anyhow!("{}: no `{SCENE_METADATA}` metadata: not a ballbot run log", args.mcap.display())
    })?;
    let scene = Scene::from_metadata(scene_metadata)?;
    if let Some(dir) = &args.screenshots {
        return screenshots(args, &scene, dir);
    }
    let (mode, rrd) = match &args.save {
        Some(path) => (RerunMode::Save, path.clone()),
        None => (
            RerunMode::parse(&args.rerun[0], args.rerun.get(1).map(String::as_str))?,
            args.mcap.with_extension("replay.rrd"),
        ),
    };
    replay(args, mode, &rrd, scene, VizConfig::default())
}

/// Replays the run into the stream `mode` opens (`rrd` is the file for `save`).
fn replay(
    args: &ReplayArgs,
    mode: RerunMode,
    rrd: &Path,
    scene: Scene,
    config: VizConfig,
) -> Result<u64> {
    let name = args.mcap.file_stem().map_or("replay".into(), |s| s.to_string_lossy().into_owned());
    let target = mode.open(&name, rrd)?;
    eprintln!("{target}");
    let mut reader = read_records(&args.mcap)?;
    let mut count = 0;
    if let Some(stream) = target.stream() {
        let mut sink = VizSink::new(stream.clone(), scene, config)?;
        for message in reader.by_ref() {
            sink.consume(&message)?;
            count += 1;
        }
        sink.finish()?;
    }
    if let Some(warning) = reader.warning() {
        eprintln!(
            "warning: {}: {warning}; replayed the {count} messages before it",
            args.mcap.display()
        );
    }
    drop(target);
    Ok(count)
}

/// `--screenshots DIR`: for each tab asked for, the replay saved with that tab first, then
/// shot by the viewer into `DIR/<tab name>.png`.
fn screenshots(args: &ReplayArgs, scene: &Scene, dir: &Path) -> Result<u64> {
    let tabs = tab_indices(&args.tabs)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let rrd = dir.join("replay.rrd");
    let mut count = 0;
    for tab in tabs {
        let config = VizConfig { first_tab: tab, ..VizConfig::default() };
        count = replay(args, RerunMode::Save, &rrd, scene.clone(), config)?;
        let png = dir.join(format!("{}.png", screenshot::file_stem(tab)));
        let shot = screenshot::shoot(&rrd, tab, &png);
        let _ = std::fs::remove_file(&rrd);
        shot?;
        eprintln!("wrote {}", png.display());
    }
    Ok(count)
}

/// The indices in [`TABS`] of the tabs named in `names` (all of them when empty).
fn tab_indices(names: &[String]) -> Result<Vec<usize>> {
    if names.is_empty() {
        return Ok((0..TABS.len()).collect());
    }
    names
        .iter()
        .map(|name| {
            TABS.iter().position(|t| t.name == name.trim()).ok_or_else(|| {
                let known: Vec<_> = TABS.iter().map(|t| t.name).collect();
                anyhow!("--tabs: no tab `{name}` (the tabs: {})", known.join(", "))
            })
        })
        .collect()
}
