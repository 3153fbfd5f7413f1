//! A Co-Simulation instance of a checked FMU, as every component that steps one uses it:
//! unpacked, its binary loaded (with libpython for a pythonfmu3 FMU), instantiated with a
//! logger that names the FMU, parameters and start values set, initialised, then stepped at a
//! fixed communication step; every status but `OK` and `Warning` is an error naming the FMU
//! and the call.

use super::archive::{Steppable, Unpacked, binary_entry};
use super::{crash, python};
use anyhow::{Context, Result};
use fmi_rs::fmi3::FMU3;
use fmi_rs::fmi3::log::Logger;
use fmi_rs::fmi3::types::{fmi3Status, fmi3ValueReference};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Writes the FMU's log messages to stderr, naming the FMU.
struct StderrLogger(PathBuf);

impl Logger for StderrLogger {
    fn log_call(&self, _status: fmi3Status, _message: &str) {}

    fn log_message(&self, status: fmi3Status, category: &str, message: &str) {
        eprintln!("FMU {} [{status:?}] {category}: {message}", self.0.display());
    }
}

/// An initialised instance of an FMU.
pub struct Instance {
    fmu: PathBuf,
    instance: Arc<FMU3>,
    /// Kept until the instance is gone (its binary and resources live there).
    _unpacked: Unpacked,
}

impl Instance {
    /// Instantiates `fmu`, sets `values` (parameters and start values) and initialises it.
    pub fn new(fmu: &Steppable, values: &[(fmi3ValueReference, f64)]) -> Result<Self> {
        let name = fmu.fmu.clone();
        let unpacked = Unpacked::new(&name)?;
        let binary = unpacked.dir().join(binary_entry(&fmu.model_identifier));
        let library = python::load_binary(&binary, &name)?;
        crash::watch(&name);
        let resources = unpacked.dir().join("resources");
        let instance = FMU3::instantiateCoSimulation(
            Box::new(library),
            resources.is_dir().then_some(resources.as_path()),
            &fmu.model.modelName,
            &fmu.model.instantiationToken,
            false,
            true,
            false,
            false,
            Arc::new(StderrLogger(name.clone())),
            false,
            None,
        )
        .with_context(|| format!("the FMU {}: fmi3InstantiateCoSimulation", name.display()))?;
        let this = Self { fmu: name, instance, _unpacked: unpacked };
        let (refs, values): (Vec<_>, Vec<_>) = values.iter().copied().unzip();
        this.set(&refs, &values, "fmi3SetFloat64 (parameters and start values)")
            .map_err(anyhow::Error::msg)?;
        let status = this.instance.enterInitializationMode(None, 0.0, None);
        this.status(status, "fmi3EnterInitializationMode").map_err(anyhow::Error::msg)?;
        let status = this.instance.exitInitializationMode();
        this.status(status, "fmi3ExitInitializationMode").map_err(anyhow::Error::msg)?;
        Ok(this)
    }

    /// The FMU file.
    pub fn fmu(&self) -> &Path {
        &self.fmu
    }

    fn status(&self, status: fmi3Status, call: &str) -> Result<(), String> {
        match status {
            fmi3Status::Ok | fmi3Status::Warning => Ok(()),
            other => Err(format!("the FMU {} returned {other:?} from {call}", self.fmu.display())),
        }
    }

    /// `fmi3SetFloat64` of `values`; `call` names them in the error.
    pub fn set(
        &self,
        refs: &[fmi3ValueReference],
        values: &[f64],
        call: &str,
    ) -> Result<(), String> {
        self.status(self.instance.setFloat64(refs, values), call)
    }

    /// `fmi3GetFloat64` of `refs` into `values`; `call` names them in the error.
    pub fn get(
        &self,
        refs: &[fmi3ValueReference],
        values: &mut [f64],
        call: &str,
    ) -> Result<(), String> {
        self.status(self.instance.getFloat64(refs, values), call)
    }

    /// `fmi3DoStep(t0, h)` of lockstep step `k`, with no early return; an FMU that asks to
    /// terminate is an error.
    pub fn do_step(&self, k: u64, t0: f64, h: f64) -> Result<(), String> {
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        let status = crash::inside(k, || {
            self.instance.doStep(t0, h, true, &mut event, &mut terminate, &mut early, &mut last)
        });
        self.status(status, "fmi3DoStep").map_err(|e| format!("{e} at step {k} (t = {t0} s)"))?;
        if terminate {
            return Err(format!(
                "the FMU {} asked to terminate the simulation at step {k}",
                self.fmu.display()
            ));
        }
        Ok(())
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // The instance is freed with the last reference to it; terminate first, as FMI asks.
        let _ = self.instance.terminate();
    }
}
