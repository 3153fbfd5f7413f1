//! The benchmarks' figures the README quotes: each benchmark writes its own into
//! `docs/bench/<bench>.json` when it runs (`cli/benches/common/record.rs`,
//! `python/bench/*.py`), with the command, date, commit and machine beside them, and the
//! README quotes figure `NAME` of that file as `<!--b:<bench>.NAME-->value<!--/b-->`
//! ([`super::inline::BENCH`]). Benchmarks are noisy, so nothing re-runs them here: the check
//! is that the README says what the committed files say.

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// One benchmark's file.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    /// The command that wrote it.
    pub command: String,
    /// When it ran (UTC, RFC 3339).
    pub date: String,
    /// The commit it ran on (`git describe --always --dirty`).
    pub commit: String,
    /// The machine: CPU model, the number of CPUs, the kernel, the load average.
    pub machine: String,
    /// How the figures came about when that is not a plain run of `command` (a note).
    #[serde(default)]
    pub source: Option<String>,
    /// The figures, name to text as the benchmark formatted them.
    pub figures: BTreeMap<String, String>,
}

impl BenchFile {
    /// Refuses a file that does not say where its figures come from.
    fn check_provenance(&self) -> Result<()> {
        let note = self.source.as_deref().unwrap_or("given");
        for (field, value) in [
            ("command", &*self.command),
            ("date", &*self.date),
            ("commit", &*self.commit),
            ("machine", &*self.machine),
            ("source", note),
        ] {
            if value.trim().is_empty() {
                bail!("`{field}` is empty: a figure must say where it comes from");
            }
        }
        Ok(())
    }
}

/// Every figure of every `*.json` file in `dir`, named `<file stem>.<figure>`, sorted.
pub fn figures(dir: &Path) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    let entries = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    for entry in entries {
        let path = entry?.path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_owned();
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let file: BenchFile = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a benchmark's figures file", path.display()))?;
        file.check_provenance().with_context(|| format!("in {}", path.display()))?;
        out.extend(file.figures.into_iter().map(|(name, value)| (format!("{stem}.{name}"), value)));
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_s_figures_are_named_by_its_stem_and_a_malformed_file_is_named() {
        let dir = std::env::temp_dir().join(format!("ballbot-bench-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = r#"{"command": "cargo bench", "date": "2026-12-24T22:00:00Z", "commit": "abc",
            "machine": "2 x cpu", "figures": {"mp_us": "26.3", "ratio": "1.09"}}"#;
        std::fs::write(dir.join("lockstep.json"), file).unwrap();
        std::fs::write(dir.join("notes.txt"), "not a figures file").unwrap();
        let got = figures(&dir).unwrap();
        assert_eq!(
            got,
            vec![
                ("lockstep.mp_us".to_owned(), "26.3".to_owned()),
                ("lockstep.ratio".to_owned(), "1.09".to_owned())
            ]
        );
        std::fs::write(dir.join("bad.json"), r#"{"figures": {}, "colour": 1}"#).unwrap();
        let err = format!("{:#}", figures(&dir).unwrap_err());
        assert!(err.contains("bad.json"), "{err}");
        std::fs::write(dir.join("bad.json"), file.replace("\"abc\"", "\"\"")).unwrap();
        let err = format!("{:#}", figures(&dir).unwrap_err());
        assert!(err.contains("bad.json") && err.contains("`commit` is empty"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
