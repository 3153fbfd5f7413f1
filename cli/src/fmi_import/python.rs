//! FMUs built with pythonfmu3 run their model in an embedded Python: their binary leaves the
//! Python C API's symbols (`Py_Initialize`, `_Py_NoneStruct`, ...) undefined, for the
//! importing process to provide, as FMPy's does (it is a Python process). `dlopen` of such a
//! binary in `ballbot` fails with `undefined symbol: _Py...`; then the importer loads libpython
//! into the process with `RTLD_GLOBAL` and loads the FMU again.
//!
//! Which libpython: `BALLBOT_LIBPYTHON` if set, else the one of the `python3` on `PATH`
//! (`sysconfig`'s `LIBDIR/INSTSONAME`), which must have the Python packages the FMU imports
//! (pythonfmu3 FMUs need `pythonfmu3` itself installed). `LD_PRELOAD=<libpython>` does the same
//! for any process.

use anyhow::{Context, Result, bail};
use fmi_rs::fmi3::native::NativeLibrary;
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The variable naming the libpython to load.
pub const LIBPYTHON_ENV: &str = "BALLBOT_LIBPYTHON";

/// Whether a failure to load an FMU's binary (or one of its causes) is that of a binary that
/// needs libpython.
pub fn needs_libpython(load_error: &(dyn std::error::Error + 'static)) -> bool {
    std::iter::successors(Some(load_error), |e| e.source()).any(|e| {
        let text = e.to_string();
        text.contains("undefined symbol: Py") || text.contains("undefined symbol: _Py")
    })
}

/// The libpython to load (see the module documentation).
fn libpython() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os(LIBPYTHON_ENV) {
        return Ok(PathBuf::from(path));
    }
    let script = "import sysconfig, os; \
                  print(os.path.join(sysconfig.get_config_var('LIBDIR'), \
                  sysconfig.get_config_var('INSTSONAME')))";
    let output = std::process::Command::new("python3")
        .args(["-c", script])
        .output()
        .context("running python3 to find libpython")?;
    if !output.status.success() {
        bail!("python3 could not say where its libpython is ({})", output.status);
    }
    Ok(PathBuf::from(String::from_utf8_lossy(&output.stdout).trim()))
}

/// Loads libpython into this process with its symbols global, for a pythonfmu3 FMU.
pub fn load_libpython() -> Result<()> {
    let path = libpython()?;
    let name = CString::new(path.as_os_str().as_encoded_bytes())
        .with_context(|| format!("libpython path {}", path.display()))?;
    // SAFETY: a valid NUL-terminated path; the handle is kept open for the process's life.
    let handle = unsafe { libc::dlopen(name.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL) };
    if handle.is_null() {
        bail!(
            "cannot load libpython {} (set {LIBPYTHON_ENV} to the libpython the FMU needs)",
            path.display()
        );
    }
    Ok(())
}

/// Loads the binary `binary` of the FMU `fmu`, with libpython first if it needs it.
pub fn load_binary(binary: &Path, fmu: &Path) -> Result<Arc<NativeLibrary>> {
    match NativeLibrary::load(binary) {
        Err(e) if needs_libpython(&e) => {
            load_libpython().with_context(|| format!("the FMU {}", fmu.display()))?;
            NativeLibrary::load(binary)
        }
        loaded => loaded,
    }
    .with_context(|| format!("the FMU {}: loading its binary", fmu.display()))
}
