//! `ballbot fmu export [--params FILE] --out plant.fmu`: the FMU's archive, with the model
//! description of the `fmu` crate, its shared library (built beside `ballbot`) and the robot
//! parameters as its resource.

use super::super::model::load_params;
use anyhow::{Context, Result, bail};
use fmu::exports::PARAMS_RESOURCE;
use fmu::{MODEL_IDENTIFIER, description::model_description};
use std::io::Write;
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;

/// Arguments of `ballbot fmu export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Robot parameters (TOML, Table 1 field names); the paper's values when absent. They are
    /// the start values of the FMU's parameters.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// The FMU file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// The file name of the `fmu` crate's shared library on this platform.
fn library_file_name() -> String {
    format!("{}fmu{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)
}

/// The FMI 3.0 platform tuple of this machine (`x86_64-linux`, `aarch64-darwin`, ...).
fn platform_tuple() -> String {
    let os = match std::env::consts::OS {
        "macos" => "darwin",
        os => os,
    };
    format!("{}-{os}", std::env::consts::ARCH)
}

/// The FMU's shared library, looked up in this order: `BALLBOT_FMU_LIBRARY` if set; beside the
/// `ballbot` binary (where `cargo build` puts it, or its `deps/`); `../lib/` of the binary's
/// folder (an install prefix: `~/.cargo/bin/ballbot` and `~/.cargo/lib/libfmu.so`, since
/// `cargo install` installs binaries only).
fn plant_library() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os("BALLBOT_FMU_LIBRARY") {
        let path = PathBuf::from(path);
        if !path.is_file() {
            bail!("BALLBOT_FMU_LIBRARY = {} is not a file", path.display());
        }
        return Ok(path);
    }
    let exe = std::env::current_exe().context("cannot locate the ballbot binary")?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let name = library_file_name();
    let candidates =
        [dir.join(&name), dir.join("deps").join(&name), dir.join("../lib").join(&name)];
    candidates.iter().find(|p| p.is_file()).cloned().with_context(|| {
        let looked: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
        format!(
            "the FMU's binary {name} is not beside ballbot (looked in {}); `cargo build \
             --release` builds it there (after `cargo install`, copy target/release/{name} to \
             the lib/ beside the bin/ of ballbot), or set BALLBOT_FMU_LIBRARY to its path",
            looked.join(", ")
        )
    })
}

/// Runs `ballbot fmu export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    let params = load_params(args.params.as_ref())?;
    let library = plant_library()?;
    let binary =
        std::fs::read(&library).with_context(|| format!("cannot read {}", library.display()))?;
    let platform = platform_tuple();
    let entries: [(String, Vec<u8>, u32); 3] = [
        ("modelDescription.xml".into(), model_description(&params).into_bytes(), 0o644),
        (
            format!("binaries/{platform}/{MODEL_IDENTIFIER}{}", std::env::consts::DLL_SUFFIX),
            binary,
            0o755,
        ),
        (format!("resources/{PARAMS_RESOURCE}"), params.to_string().into_bytes(), 0o644),
    ];
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut archive = zip::ZipWriter::new(file);
    for (name, bytes, mode) in &entries {
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(*mode);
        archive.start_file(name.as_str(), options)?;
        archive.write_all(bytes)?;
    }
    archive.finish().with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "wrote {}: FMI 3.0 Co-Simulation FMU {MODEL_IDENTIFIER} for {platform}, {} variables",
        args.out.display(),
        fmu::variables::VARIABLES.len()
    );
    Ok(())
}
