//! Rerun visualisation of a run, live or replayed from its MCAP file, through one code path:
//! [`VizSink`] consumes [`recording::Message`]s (a live sample becomes one with
//! [`recording::Message::from_sample`], a replayed one comes from
//! [`recording::read_records`]) and logs them to a `rerun::RecordingStream`.
//!
//! [`RerunMode`] is the `--rerun off|auto|spawn|save|connect <addr>` choice and opens the
//! stream; [`VizSink::new`] sends the viewer layout ([`layout::TABS`], tabs by concern, written by
//! [`blueprint::Layout`]) with the scene's map frame; [`Scene`] is the
//! static part of the view (robot dimensions, obstacles, RRT* tree, waypoints), which a run
//! stores in its MCAP metadata ([`SCENE_METADATA`]) so that the replay draws it too;
//! [`FoxgloveView`] writes the run in Foxglove's well-known schemas into the MCAP file.

pub mod blueprint;
pub mod foxglove;
pub mod layout;
pub mod legend;
pub mod mode;
pub mod scene;
pub mod screenshot;
pub mod series;
pub mod sink;

pub use blueprint::{Layout, MapFrame};
pub use foxglove::FoxgloveView;
pub use mode::{RerunMode, VizTarget};
pub use scene::{SCENE_METADATA, Scene};
pub use sink::{VizConfig, VizSink};

/// Why visualisation failed.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The scene or the viewer configuration holds an impossible value.
    #[error("visualisation scene: {0}")]
    BadScene(String),
    /// The `--rerun` argument is not understood.
    #[error("--rerun: {0}")]
    BadMode(String),
    /// The Rerun SDK refused (no viewer to spawn, bad address, file not writable, ...).
    #[error("Rerun: {0}")]
    Rerun(String),
    /// A message lacks a field the view needs.
    #[error("visualisation: {0}")]
    Field(#[from] recording::FieldError),
    /// A message is unusable (e.g. a non-finite simulated time).
    #[error("visualisation: {0}")]
    Message(String),
}

#[cfg(test)]
mod tests;
