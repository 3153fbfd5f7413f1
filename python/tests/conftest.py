"""Shared pieces of the ``ballbot`` package's tests: the repository, the ``ballbot`` binary
(``BALLBOT_BIN``, else ``target/release/ballbot``: ``cargo build --release`` makes it), its
``model`` JSON, and scenario variants."""

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples" / "python"))

# The LQR weights of Eq. 97 (diagonals), as `ballbot model` and the built-in LQR-3D use them.
Q_LQR = [5.0, 5.0, 9.0, 9.0, 3.0, 5.0, 5.0, 9.0, 9.0, 3.0]
R_LQR = [3.0, 3.0, 3.0]


def ballbot_bin() -> Path:
    path = Path(os.environ.get("BALLBOT_BIN", ROOT / "target" / "release" / "ballbot"))
    assert path.is_file(), f"{path} is missing: cargo build --release (or set BALLBOT_BIN)"
    return path


def ballbot_model(tmp: Path, q, dq, tau, params: dict | None = None) -> dict:
    """`ballbot model`'s JSON at one state, for the robot Table 1 with `params`."""
    args = [str(ballbot_bin()), "model"]
    if params:
        file = tmp / "params.toml"
        file.write_text(tomli_w.dumps({k: float(v) for k, v in params.items()}))
        args += ["--params", str(file)]
    for name, values in (("q", q), ("dq", dq), ("tau", tau)):
        args.append(f"--{name}=" + ",".join(repr(float(v)) for v in values))
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def scenario_variant(tmp: Path, base: str, name: str, change) -> Path:
    """Scenario `scenarios/<base>.toml` as a table changed by `change(table)`, written to
    `tmp/<name>.toml`."""
    table = tomllib.loads((ROOT / "scenarios" / f"{base}.toml").read_text())
    change(table)
    file = tmp / f"{name}.toml"
    file.write_text(tomli_w.dumps(table))
    return file


@pytest.fixture
def tmp(tmp_path: Path) -> Path:
    return tmp_path


def ballbot_run(tmp: Path, scenario: Path, name: str, *args: str) -> Path:
    """Runs `ballbot run scenario` (multi-process unless `--in-process` is among `args`) with
    its MCAP in `tmp/name`; returns that folder."""
    out = tmp / name
    command = [str(ballbot_bin()), "run", str(scenario), "--out", str(out), "--rerun", "off"]
    done = subprocess.run(command + list(args), cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def mcap_topic(path: Path, topic: str) -> list:
    """The decoded messages of `topic` in the MCAP file `path`, read by the PyPI `mcap`
    reader (not ours), in step order."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        found = [m for _, _, _, m in reader.iter_decoded_messages(topics=[topic])]
    return sorted(found, key=lambda m: m.step)
