//! `ballbot sweep ... --slurm K`: a Slurm job array with one shard per array task
//! (`SLURM_ARRAY_TASK_ID`), a merge job that runs once the whole array has succeeded, and the
//! two `sbatch` calls that submit them. Every path in them is absolute, so the sweep's folder
//! must be on a file system the compute nodes share, as the binary and the scenario must.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The files `--slurm` writes into the sweep's folder.
#[derive(Debug)]
pub struct SlurmFiles {
    /// The job array: `sweep.sbatch`.
    pub array: PathBuf,
    /// The merge job: `merge.sbatch`.
    pub merge: PathBuf,
    /// `submit.sh`: submits both, the merge depending on the array.
    pub submit: PathBuf,
}

/// `s` quoted for a POSIX shell.
fn quoted(s: &str) -> String {
    shell_words::quote(s).into_owned()
}

/// Writes the job array for `shards` shards into `out`. `shard_args` is the `ballbot sweep`
/// command line of the sweep without `--shard`, `--out`, `--resume` and `--threads`; each task
/// runs it on `cpus` threads with its shard and `out/shard-<task>`, resuming what an earlier
/// attempt of the task left (a requeued task loses no finished run).
pub fn write(out: &Path, shards: u64, cpus: usize, shard_args: &[String]) -> Result<SlurmFiles> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let out = std::path::absolute(out).context("the sweep folder's absolute path")?;
    let exe = std::env::current_exe().context("the path of this ballbot binary")?;
    let exe = quoted(&exe.to_string_lossy());
    let dir = quoted(&out.to_string_lossy());
    let args: Vec<String> = shard_args.iter().map(|a| quoted(a)).collect();
    let args = args.join(" ");
    let array = format!(
        "#!/bin/bash\n\
         # One shard of the sweep per array task (written by `ballbot sweep --slurm {shards}`).\n\
         #SBATCH --job-name=ballbot-sweep\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={log}\n\
         set -euo pipefail\n\
         exec {exe} sweep {args} --threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" \\\n    \
         --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" --out {dir}/shard-\"${{SLURM_ARRAY_TASK_ID}}\" --resume\n",
        last = shards - 1,
        log = quoted(&format!("{}/slurm-%A_%a.out", out.display())),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # Merges the shards into sweep.md and sweep.json (written by `ballbot sweep --slurm {shards}`).\n\
         #SBATCH --job-name=ballbot-sweep-merge\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={log}\n\
         set -euo pipefail\n\
         exec {exe} sweep merge {dir} --out {dir}\n",
        log = quoted(&format!("{}/slurm-merge-%j.out", out.display())),
    );
    let files = SlurmFiles {
        array: out.join("sweep.sbatch"),
        merge: out.join("merge.sbatch"),
        submit: out.join("submit.sh"),
    };
    let submit = format!(
        "#!/bin/bash\n\
         # Submits the sweep's job array and its merge job; options (e.g. -p PARTITION) go to both.\n\
         set -euo pipefail\n\
         array=$(sbatch --parsable \"$@\" {array})\n\
         array=${{array%%;*}}\n\
         merge=$(sbatch --parsable \"$@\" --dependency=afterok:\"$array\" {merge})\n\
         echo \"submitted job array $array ({shards} shards) and merge job ${{merge%%;*}}\"\n",
        array = quoted(&files.array.to_string_lossy()),
        merge = quoted(&files.merge.to_string_lossy()),
    );
    for (path, text) in [(&files.array, array), (&files.merge, merge), (&files.submit, submit)] {
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(files)
}
