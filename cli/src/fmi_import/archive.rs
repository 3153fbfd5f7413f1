//! An FMU's archive, unpacked, with its model description read by `fmi-rs`; an FMU the
//! lockstep cannot step is refused here, with its name and the reason.

use crate::commands::fmu::info;
use anyhow::{Context, Result, bail};
use fmi_rs::fmi3::native::PLATFORM_TUPLE;
use fmi_rs::model_description::fmi3::{ModelDescription, VariableType};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An FMU unpacked into a fresh folder, removed when dropped.
pub struct Unpacked(PathBuf);

impl Unpacked {
    /// Unpacks `fmu` into a new folder of the temporary directory.
    pub fn new(fmu: &Path) -> Result<Self> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir = std::env::temp_dir().join(format!("ballbot-fmu-{}-{nanos}", std::process::id()));
        let file =
            std::fs::File::open(fmu).with_context(|| format!("cannot open {}", fmu.display()))?;
        zip::ZipArchive::new(file)
            .and_then(|mut archive| archive.extract(&dir))
            .with_context(|| format!("cannot unpack {} into {}", fmu.display(), dir.display()))?;
        Ok(Self(dir))
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.0
    }
}

impl Drop for Unpacked {
    fn drop(&mut self) {
        // Best effort: a folder left in the temporary directory harms nothing.
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The file name of a model's binary for this platform, under `binaries/<tuple>/`.
pub fn binary_entry(model_identifier: &str) -> String {
    format!("binaries/{PLATFORM_TUPLE}/{model_identifier}{}", std::env::consts::DLL_SUFFIX)
}

/// An FMU the lockstep can step: a Co-Simulation FMU with a binary for this platform that
/// needs neither clocks nor event mode.
pub struct Steppable {
    /// The FMU file, as the scenario names it (for messages).
    pub fmu: PathBuf,
    /// What its `modelDescription.xml` declares.
    pub model: Arc<ModelDescription>,
    /// The Co-Simulation model identifier (the binary's name).
    pub model_identifier: String,
}

impl Steppable {
    /// Reads `fmu` and refuses it, with the reason, if the lockstep cannot step it.
    pub fn check(fmu: &Path) -> Result<Self> {
        // Our reader first: its errors name what is wrong (not a zip, no model description,
        // FMI 2.0).
        let declaration = info::read(fmu)?;
        let name = fmu.display();
        let interfaces: Vec<&str> =
            declaration.interfaces.iter().map(|(n, _)| n.as_str()).collect();
        let Some((_, cs)) = declaration.interfaces.iter().find(|(n, _)| n == "CoSimulation") else {
            bail!(
                "the FMU {name} has no Co-Simulation interface (it declares {interfaces:?}): the \
                 lockstep steps Co-Simulation FMUs only, not Model Exchange or Scheduled Execution"
            );
        };
        let Some((_, model_identifier)) = cs.iter().find(|(n, _)| n == "modelIdentifier") else {
            bail!("the FMU {name}'s <CoSimulation> has no modelIdentifier");
        };
        if !declaration.platforms.iter().any(|p| p == PLATFORM_TUPLE) {
            let have = if declaration.platforms.is_empty() {
                "none".to_owned()
            } else {
                declaration.platforms.join(", ")
            };
            bail!(
                "the FMU {name} has no binary for this platform ({PLATFORM_TUPLE}; it has \
                 binaries for: {have})"
            );
        }
        let file = std::fs::File::open(fmu)?;
        let mut archive = zip::ZipArchive::new(file)?;
        let entry = binary_entry(model_identifier);
        if archive.by_name(&entry).is_err() {
            bail!(
                "the FMU {name} has no binary {entry} (its modelIdentifier is {model_identifier:?})"
            );
        }
        let mut xml = String::new();
        std::io::Read::read_to_string(&mut archive.by_name("modelDescription.xml")?, &mut xml)?;
        let model = ModelDescription::from_string(&xml)
            .with_context(|| format!("the FMU {name}: modelDescription.xml"))?;
        let clocks: Vec<&str> = model
            .modelVariables
            .iter()
            .filter(|v| {
                matches!(v.variableType, VariableType::Clock { .. }) || !v.clocks.is_empty()
            })
            .map(|v| v.name.as_str())
            .collect();
        if !clocks.is_empty() {
            bail!(
                "the FMU {name} has clocks or clocked variables ({}): they need event mode, which \
                 the lockstep does not give (it steps at a fixed communication step)",
                clocks.join(", ")
            );
        }
        let model_identifier = model_identifier.clone();
        Ok(Self { fmu: fmu.to_path_buf(), model: Arc::new(model), model_identifier })
    }
}
