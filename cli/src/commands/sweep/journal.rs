//! A sweep's results on disk, one folder per shard: `manifest.json` says which sweep and which
//! shard, `runs.jsonl` holds one JSON line per finished run, appended by a single `write(2)` as
//! the run ends. A killed shard loses the runs in flight and nothing else; a last line cut short
//! by the kill is recognised (no newline at its end) and cut off on `--resume`, so its run is
//! done again.

use super::RunRecord;
use super::shard::Shard;
use super::variation::{Ranges, Variation};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use sim::Scenario;
use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The manifest's file name.
pub const MANIFEST: &str = "manifest.json";
/// The run lines' file name.
pub const RUNS: &str = "runs.jsonl";
/// The version of the folder's format; a folder of another version is refused.
pub const FORMAT: u32 = 1;

/// Everything that decides a sweep's numbers: two folders with equal definitions hold runs of
/// the same sweep, whatever their shards.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Definition {
    /// The scenario every run varies (after `--duration`).
    pub scenario: Scenario,
    /// The ranges the variations are drawn from.
    pub ranges: Ranges,
    /// The controllers, in report order (`hsmc-eso`, ...).
    pub controllers: Vec<String>,
    /// The seed of run index 0; run `i` has seed `first_seed + i`.
    pub first_seed: u64,
    /// The number of run indices (seeds).
    pub seeds: u64,
}

impl Definition {
    /// The seed of run index `i`.
    pub fn seed(&self, i: u64) -> u64 {
        self.first_seed + i
    }

    /// The variation of run index `i`: a function of `(first_seed, i)` alone.
    pub fn variation(&self, i: u64) -> Variation {
        Variation::draw(self.seed(i), self.scenario.duration_s, &self.ranges)
    }

    /// The first thing in which `other` differs from this definition, in words; `None` when
    /// they are the same sweep.
    pub fn difference(&self, other: &Definition) -> Option<String> {
        if self.scenario != other.scenario {
            Some(format!(
                "the scenario differs (`{}`, {} s against `{}`, {} s, or a setting inside)",
                self.scenario.name,
                self.scenario.duration_s,
                other.scenario.name,
                other.scenario.duration_s
            ))
        } else if self.ranges != other.ranges {
            Some(format!("the variation ranges differ ({} against {})", self.ranges, other.ranges))
        } else if self.controllers != other.controllers {
            Some(format!(
                "the controllers differ ({} against {})",
                self.controllers.join(","),
                other.controllers.join(",")
            ))
        } else if (self.first_seed, self.seeds) != (other.first_seed, other.seeds) {
            Some(format!(
                "the seeds differ ({} from {} against {} from {})",
                self.seeds, self.first_seed, other.seeds, other.first_seed
            ))
        } else {
            None
        }
    }
}

/// `manifest.json`: the sweep and the shard a folder holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// The shard.
    pub shard: Shard,
    /// The sweep.
    pub definition: Definition,
}

/// One line of `runs.jsonl`: a finished run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLine {
    /// The run index (`seed - first_seed`).
    pub index: u64,
    /// The index's variation: its parameter factors and push (and noise).
    pub variation: Variation,
    /// The controller, every metric, and the outcome.
    pub run: RunRecord,
}

/// What a shard's folder holds.
#[derive(Clone, Debug)]
pub struct ShardFolder {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// Its complete run lines, in the order they were written.
    pub lines: Vec<RunLine>,
    /// Bytes of complete lines: where a last line cut short by a kill begins.
    complete_len: u64,
    /// Whether a last line was cut short.
    pub cut_short: bool,
}

impl ShardFolder {
    /// Whether `dir` holds a shard (has a manifest).
    pub fn is_shard(dir: &Path) -> bool {
        dir.join(MANIFEST).is_file()
    }

    /// Reads a shard folder; a line that is complete but unreadable is an error naming the
    /// file and line, a last line without its newline is counted as cut short.
    pub fn read(dir: &Path) -> Result<ShardFolder> {
        let manifest_path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&manifest_path).with_context(|| {
            format!("{} holds no sweep shard (reading {MANIFEST})", dir.display())
        })?;
        let manifest: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a sweep manifest", manifest_path.display()))?;
        if manifest.format != FORMAT {
            bail!(
                "{} is of format {}, this ballbot reads format {FORMAT}",
                manifest_path.display(),
                manifest.format
            );
        }
        let runs_path = dir.join(RUNS);
        let bytes = match std::fs::read(&runs_path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(e).with_context(|| format!("reading {}", runs_path.display())),
        };
        let complete_len = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        let mut lines = Vec::new();
        for (n, line) in bytes[..complete_len].split(|&b| b == b'\n').enumerate() {
            if line.is_empty() {
                continue;
            }
            let parsed: RunLine = serde_json::from_slice(line).with_context(|| {
                format!("{} line {}: not a run line", runs_path.display(), n + 1)
            })?;
            if parsed.index >= manifest.definition.seeds || !manifest.shard.contains(parsed.index) {
                bail!(
                    "{} line {}: run index {} is not one of shard {} of {} seeds",
                    runs_path.display(),
                    n + 1,
                    parsed.index,
                    manifest.shard,
                    manifest.definition.seeds
                );
            }
            lines.push(parsed);
        }
        Ok(ShardFolder {
            dir: dir.to_path_buf(),
            manifest,
            lines,
            complete_len: complete_len as u64,
            cut_short: complete_len < bytes.len(),
        })
    }

    /// The number of runs this shard has in all (its indices times the controllers).
    pub fn total_runs(&self) -> u64 {
        let d = &self.manifest.definition;
        self.manifest.shard.indices(d.seeds).count() as u64 * d.controllers.len() as u64
    }
}

/// The appending end of a shard's `runs.jsonl`.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
}

impl Journal {
    /// Starts shard `manifest` in `dir`, or continues the one there: returns the journal and
    /// the runs it already has. A folder of another sweep or shard is refused (nothing is
    /// overwritten); one of the same shard is continued with `resume`, and without it only if
    /// it is complete (then there is nothing to run and the report is written again).
    pub fn open(dir: &Path, manifest: &Manifest, resume: bool) -> Result<(Journal, Vec<RunLine>)> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(RUNS);
        let done = if ShardFolder::is_shard(dir) {
            let existing = ShardFolder::read(dir)?;
            if let Some(why) = manifest.definition.difference(&existing.manifest.definition) {
                bail!(
                    "{} holds another sweep: {why}; choose another --out or remove the folder",
                    dir.display()
                );
            }
            if existing.manifest.shard != manifest.shard {
                bail!(
                    "{} holds shard {}, not {}; choose another --out",
                    dir.display(),
                    existing.manifest.shard,
                    manifest.shard
                );
            }
            let complete =
                !existing.cut_short && existing.lines.len() as u64 == existing.total_runs();
            if !(resume || complete) {
                bail!(
                    "{} already holds {} of the {} runs of shard {}: pass --resume to continue \
                     it, or choose another --out",
                    dir.display(),
                    existing.lines.len(),
                    existing.total_runs(),
                    existing.manifest.shard
                );
            }
            if existing.cut_short {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .with_context(|| format!("opening {}", path.display()))?;
                file.set_len(existing.complete_len)
                    .with_context(|| format!("cutting the last line off {}", path.display()))?;
            }
            existing.lines
        } else {
            let manifest_path = dir.join(MANIFEST);
            std::fs::write(&manifest_path, serde_json::to_string_pretty(manifest)? + "\n")
                .with_context(|| format!("writing {}", manifest_path.display()))?;
            Vec::new()
        };
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok((Journal { file, path }, done))
    }

    /// Appends one finished run as one line, in one write.
    pub fn append(&mut self, line: &RunLine) -> Result<()> {
        let mut text = serde_json::to_string(line)?;
        text.push('\n');
        self.file
            .write_all(text.as_bytes())
            .with_context(|| format!("appending to {}", self.path.display()))
    }
}
