//! Merging shard folders into one sweep: every run index of every controller exactly once
//! (a missing one is an error that lists them all, two different results of one run are an
//! error, the same result twice is counted once and said), then the same [`SweepResult`] the
//! single-machine sweep builds, through the same [`assemble`].

use super::journal::{Definition, RunLine, ShardFolder};
use super::{SweepResult, distributions};
use crate::commands::compare::parse_laws;
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The sweep's result from its runs, one line per run index and controller (in any order).
pub fn assemble(definition: &Definition, mut lines: Vec<RunLine>) -> Result<SweepResult> {
    let laws = parse_laws(&definition.controllers)?;
    let position = |c: &str| definition.controllers.iter().position(|n| n == c);
    lines.sort_by_key(|l| (l.index, position(&l.run.controller)));
    let mut variations = Vec::with_capacity(definition.seeds as usize);
    for line in &lines {
        if variations.len() as u64 == line.index {
            variations.push(line.variation.clone());
        }
    }
    let scenario = &definition.scenario;
    let runs: Vec<_> = lines.into_iter().map(|l| l.run).collect();
    let tilt_bound = scenario.controller.config.theta_max;
    Ok(SweepResult {
        scenario: scenario.name.clone(),
        duration_s: scenario.duration_s,
        tilt_bound_rad: tilt_bound,
        ranges: definition.ranges,
        variations,
        distributions: distributions(&runs, &laws, tilt_bound),
        runs,
    })
}

/// The shard folders named by `dirs`: each is a shard folder, or a folder whose immediate
/// subfolders include shard folders (a sweep's output folder), in name order.
pub fn find_shards(dirs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    for dir in dirs {
        if ShardFolder::is_shard(dir) {
            found.push(dir.clone());
            continue;
        }
        let entries = std::fs::read_dir(dir)
            .map_err(|e| anyhow::anyhow!("{}: not a readable folder: {e}", dir.display()))?;
        let mut children: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| ShardFolder::is_shard(p))
            .collect();
        if children.is_empty() {
            bail!("{} is no sweep shard and holds none", dir.display());
        }
        children.sort();
        found.append(&mut children);
    }
    Ok(found)
}

/// Run indices as short ranges: `0-4, 7, 9-10`.
fn ranges_text(indices: &[u64]) -> String {
    let mut out = String::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        while i + 1 < indices.len() && indices[i + 1] == indices[i] + 1 {
            i += 1;
        }
        let sep = if out.is_empty() { "" } else { ", " };
        if indices[i] == start {
            let _ = write!(out, "{sep}{start}");
        } else {
            let _ = write!(out, "{sep}{start}-{}", indices[i]);
        }
        i += 1;
    }
    out
}

/// A merge's outcome: the sweep, and what was noticed on the way (runs found twice).
#[derive(Debug)]
pub struct Merged {
    /// The whole sweep.
    pub result: SweepResult,
    /// One line per run found in two folders with the same result.
    pub notes: Vec<String>,
}

/// Merges shard folders of one sweep.
pub fn merge(folders: &[ShardFolder]) -> Result<Merged> {
    let Some(first) = folders.first() else { bail!("no shard folder to merge") };
    let definition = &first.manifest.definition;
    for other in &folders[1..] {
        if let Some(why) = definition.difference(&other.manifest.definition) {
            bail!(
                "{} and {} are shards of different sweeps: {why}",
                first.dir.display(),
                other.dir.display()
            );
        }
    }
    let mut seen: BTreeMap<(u64, &str), (&RunLine, &Path)> = BTreeMap::new();
    let mut notes = Vec::new();
    for folder in folders {
        for line in &folder.lines {
            let key = (line.index, line.run.controller.as_str());
            if !definition.controllers.iter().any(|c| c == key.1) {
                bail!(
                    "{}: run {} is of controller `{}`, which the sweep does not have",
                    folder.dir.display(),
                    line.index,
                    key.1
                );
            }
            match seen.get(&key) {
                None => {
                    seen.insert(key, (line, &folder.dir));
                }
                Some((earlier, dir)) if *earlier == line => notes.push(format!(
                    "run {} of {} is in {} and in {}, with the same result: counted once",
                    key.0,
                    key.1,
                    dir.display(),
                    folder.dir.display()
                )),
                Some((_, dir)) => bail!(
                    "run {} of {} is in {} and in {} with different results: the folders do \
                     not hold one sweep's runs; nothing was merged",
                    key.0,
                    key.1,
                    dir.display(),
                    folder.dir.display()
                ),
            }
        }
    }
    let mut missing = Vec::new();
    for controller in &definition.controllers {
        let absent: Vec<u64> =
            (0..definition.seeds).filter(|&i| !seen.contains_key(&(i, controller))).collect();
        if !absent.is_empty() {
            missing.push(format!(
                "{controller}: {} of {} runs missing (indices {})",
                absent.len(),
                definition.seeds,
                ranges_text(&absent)
            ));
        }
    }
    if !missing.is_empty() {
        bail!(
            "the shards do not cover the sweep; nothing was merged (finish or resume the shards \
             that hold these indices):\n  {}",
            missing.join("\n  ")
        );
    }
    let lines = seen.into_values().map(|(line, _)| line.clone()).collect();
    Ok(Merged { result: assemble(definition, lines)?, notes })
}

/// `ballbot sweep status`: per shard folder, runs done out of its total.
pub fn status(folders: &[ShardFolder]) -> String {
    let mut out = String::new();
    let (mut done, mut total) = (0, 0);
    for f in folders {
        let (d, t) = (f.lines.len() as u64, f.total_runs());
        done += d;
        total += t;
        let _ = writeln!(
            out,
            "{}: shard {}, {d}/{t} runs done{}{}",
            f.dir.display(),
            f.manifest.shard,
            if d == t { " (complete)" } else { "" },
            if f.cut_short {
                "; its last line was cut short and is redone on --resume"
            } else {
                ""
            },
        );
    }
    if let Some(first) = folders.first() {
        let count = first.manifest.shard.count;
        if folders.iter().all(|f| f.manifest.shard.count == count) {
            let absent: Vec<u64> = (0..count)
                .filter(|&i| folders.iter().all(|f| f.manifest.shard.index != i))
                .collect();
            if !absent.is_empty() {
                let absent = ranges_text(&absent);
                let _ = writeln!(out, "shard folders missing: I = {absent} of --shard I/{count}");
            }
        }
        let d = &first.manifest.definition;
        let whole = d.seeds * d.controllers.len() as u64;
        let _ = writeln!(
            out,
            "in all: {done}/{total} runs done in {} folders; the sweep has {whole} runs ({} seeds \
             x {} controllers)",
            folders.len(),
            d.seeds,
            d.controllers.len()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::ranges_text;

    #[test]
    fn index_ranges_are_short() {
        assert_eq!(ranges_text(&[0, 1, 2, 4, 7, 8]), "0-2, 4, 7-8");
        assert_eq!(ranges_text(&[5]), "5");
        assert_eq!(ranges_text(&[]), "");
    }
}
