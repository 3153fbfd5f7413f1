//! Where the Rerun stream goes (`--rerun off|auto|spawn|save|connect <addr>`); the viewer
//! layout ([`crate::layout`]) follows with the scene ([`crate::VizSink::new`]).

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rerun::RecordingStream;

use super::VizError;

/// Address used by `connect` without one (a viewer started with `rerun` listens there).
pub const DEFAULT_CONNECT: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Application id of every stream (the viewer groups recordings by it).
pub const APP_ID: &str = "ballbot";

/// The `--rerun` choice.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RerunMode {
    /// No visualisation.
    Off,
    /// Spawn the viewer if `rerun` is in `PATH` and a display is set, else save to the `.rrd`
    /// file (the default).
    Auto,
    /// Spawn the viewer (`rerun` must be in `PATH`).
    Spawn,
    /// Write the `.rrd` file.
    Save,
    /// Stream to a running viewer at this gRPC proxy URL.
    Connect(String),
}

impl RerunMode {
    /// The mode from the `--rerun` word and its optional address (only `connect` takes one:
    /// `host:port` or a full `rerun+http://host:port/proxy` URL).
    pub fn parse(mode: &str, addr: Option<&str>) -> Result<Self, VizError> {
        let bad = |why: String| Err(VizError::BadMode(why));
        match (mode, addr) {
            ("off", None) => Ok(Self::Off),
            ("auto", None) => Ok(Self::Auto),
            ("spawn", None) => Ok(Self::Spawn),
            ("save", None) => Ok(Self::Save),
            ("connect", None) => Ok(Self::Connect(DEFAULT_CONNECT.to_owned())),
            ("connect", Some(addr)) => Ok(Self::Connect(proxy_url(addr)?)),
            (m @ ("off" | "auto" | "spawn" | "save"), Some(a)) => {
                bad(format!("`{m}` takes no address (got `{a}`)"))
            }
            (m, _) => bad(format!("unknown mode `{m}`: use off, auto, spawn, save or connect")),
        }
    }

    /// Opens the stream. `rrd` is the file for `save` (and for `auto` without a viewer).
    pub fn open(&self, recording_name: &str, rrd: &Path) -> Result<VizTarget, VizError> {
        let builder = || rerun::RecordingStreamBuilder::new(APP_ID).recording_name(recording_name);
        let rerun_err = |e: rerun::RecordingStreamError| VizError::Rerun(e.to_string());
        let save = || -> Result<VizTarget, VizError> {
            let stream = builder().save(rrd).map_err(rerun_err)?;
            Ok(VizTarget::Saved { stream, path: rrd.to_path_buf() })
        };
        match self {
            Self::Off => Ok(VizTarget::Off),
            Self::Save => save(),
            Self::Auto if !rerun_in_path() || !has_display() => save(),
            Self::Auto | Self::Spawn => {
                let stream = builder().spawn().map_err(rerun_err)?;
                Ok(VizTarget::Viewer { stream })
            }
            Self::Connect(url) => {
                let stream = builder().connect_grpc_opts(url.clone()).map_err(rerun_err)?;
                Ok(VizTarget::Connected { stream, url: url.clone() })
            }
        }
    }
}

impl FromStr for RerunMode {
    type Err = VizError;

    /// `off`, `auto`, `spawn`, `save`, `connect` or `connect=<addr>`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.split_once('=') {
            Some(("connect", addr)) => Self::parse("connect", Some(addr)),
            _ => Self::parse(s, None),
        }
    }
}

/// The full gRPC proxy URL for `addr` (`host:port` or already a `rerun+http(s)://` URL).
fn proxy_url(addr: &str) -> Result<String, VizError> {
    if addr.starts_with("rerun+http://") || addr.starts_with("rerun+https://") {
        return Ok(addr.to_owned());
    }
    match addr.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => {
            Ok(format!("rerun+http://{addr}/proxy"))
        }
        _ => Err(VizError::BadMode(format!(
            "connect address `{addr}` is neither host:port nor a rerun+http:// URL"
        ))),
    }
}

/// Whether an executable `rerun` is in `PATH`.
pub fn rerun_in_path() -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|dir| is_executable(&dir.join("rerun")))
    })
}

/// Whether a viewer window can open: on Linux an X11 or Wayland display must be set (over SSH or
/// in CI there is none, and a spawned viewer would exit at once).
pub fn has_display() -> bool {
    !cfg!(target_os = "linux")
        || ["DISPLAY", "WAYLAND_DISPLAY"]
            .iter()
            .any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()))
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt as _;
    path.metadata().is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Where an opened stream goes; `Display` says so in one line for the terminal.
pub enum VizTarget {
    /// Visualisation is off.
    Off,
    /// Streaming to a spawned viewer.
    Viewer {
        /// The stream.
        stream: RecordingStream,
    },
    /// Writing an `.rrd` file.
    Saved {
        /// The stream.
        stream: RecordingStream,
        /// The file.
        path: PathBuf,
    },
    /// Streaming to a running viewer.
    Connected {
        /// The stream.
        stream: RecordingStream,
        /// The viewer's URL.
        url: String,
    },
}

impl VizTarget {
    /// The stream, unless visualisation is off.
    pub fn stream(&self) -> Option<&RecordingStream> {
        match self {
            Self::Off => None,
            Self::Viewer { stream }
            | Self::Saved { stream, .. }
            | Self::Connected { stream, .. } => Some(stream),
        }
    }
}

impl fmt::Display for VizTarget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Off => write!(f, "Rerun: off"),
            Self::Viewer { .. } => write!(f, "Rerun: streaming to the spawned viewer"),
            Self::Saved { path, .. } => write!(
                f,
                "Rerun: writing {p} (open it with `rerun {p}`; `pip install rerun-sdk==0.36.3` \
                 provides the viewer)",
                p = path.display()
            ),
            Self::Connected { url, .. } => write!(f, "Rerun: streaming to the viewer at {url}"),
        }
    }
}
