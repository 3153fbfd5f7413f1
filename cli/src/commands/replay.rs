//! `ballbot replay <run.mcap>`: the run's Rerun view rebuilt from its log, through the same
//! sink as the live view ([`viz::VizSink`]), live in the viewer or saved as `.rrd`.

use anyhow::{Context, Result, anyhow};
use recording::{read_metadata, read_records};
use std::path::PathBuf;
use viz::{RerunMode, SCENE_METADATA, Scene, VizConfig, VizSink};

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
}

/// Runs `ballbot replay`; returns the number of messages replayed.
pub fn run(args: &ReplayArgs) -> Result<u64> {
    let (metadata, _) =
        read_metadata(&args.mcap).with_context(|| format!("reading {}", args.mcap.display()))?;
    let scene_metadata = metadata.get(SCENE_METADATA).ok_or_else(|| {
        anyhow!("{}: no `{SCENE_METADATA}` metadata: not a ballbot run log", args.mcap.display())
    })?;
    let scene = Scene::from_metadata(scene_metadata)?;
    let (mode, rrd) = match &args.save {
        Some(path) => (RerunMode::Save, path.clone()),
        None => (
            RerunMode::parse(&args.rerun[0], args.rerun.get(1).map(String::as_str))?,
            args.mcap.with_extension("replay.rrd"),
        ),
    };
    let name = args.mcap.file_stem().map_or("replay".into(), |s| s.to_string_lossy().into_owned());
    let target = mode.open(&name, &rrd)?;
    eprintln!("{target}");
    let mut reader = read_records(&args.mcap)?;
    let mut count = 0;
    if let Some(stream) = target.stream() {
        let mut sink = VizSink::new(stream.clone(), scene, VizConfig::default())?;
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
