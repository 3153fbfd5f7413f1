"""A Python benchmark's figures, written where the README takes them from:
`docs/bench/<bench>.json`, in the format of the Rust benchmarks' `cli/benches/common/record.rs`
(the command, date, commit and machine beside the figures), which `ballbot results` fills into
the README's `<!--b:<bench>.NAME-->` markers and `ballbot results --check` holds it to."""

import datetime
import json
import os
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _machine() -> str:
    model = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    load = Path("/proc/loadavg").read_text().split()[0]
    return f"{len(os.sched_getaffinity(0))} x {model} (Linux {platform.release()}), load {load}"


def _commit() -> str:
    out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                         capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def write_record(bench: str, command: str, figures: dict[str, str]) -> None:
    """Writes `docs/bench/<bench>.json` with `figures` (name to text as the README quotes it)."""
    record = {
        "command": command,
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "commit": _commit(),
        "machine": _machine(),
        "figures": figures,
    }
    path = ROOT / "docs" / "bench" / f"{bench}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {path} (then `cargo run --release -- results` fills the README)")
