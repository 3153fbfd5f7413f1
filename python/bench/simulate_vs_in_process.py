"""The wall time of the lockstep (`summary.json`'s `wall_time_s`, planning excluded) of
`ballbot.simulate` of scenario 1 with the example PD-ESO in Python against
`ballbot run --in-process` with the built-in PD-ESO (no MCAP, no viewer), and the time of the
Python steps alone (the example's `step` called on the same run's inputs).

    python3 python/bench/simulate_vs_in_process.py [BALLBOT_BIN]

Prints the medians of 5 repetitions in seconds and the ratio, and writes them to
`docs/bench/simulate_vs_in_process.json` (`simulate_s`, `steps_s`, `in_process_s`, `ratio`,
`ratio_without_steps`, `runs`; see `record.py`).
"""

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples" / "python"))

import ballbot  # noqa: E402
from pd_eso import PdEso  # noqa: E402
from record import write_record  # noqa: E402

SCENARIO = ROOT / "scenarios" / "rest_to_rest.toml"


class Timed(PdEso):
    """PD-ESO that adds up the wall time of its own steps."""

    def __init__(self):
        super().__init__()
        self.spent = 0.0

    def step(self, inp):
        start = time.perf_counter()
        tau = super().step(inp)
        self.spent += time.perf_counter() - start
        return tau


def simulate() -> tuple[float, float]:
    law = Timed()
    return ballbot.simulate(law, SCENARIO).summary["wall_time_s"], law.spent


def in_process(binary: str) -> float:
    with tempfile.TemporaryDirectory() as out:
        command = [binary, "run", str(SCENARIO), "--in-process", "--controller", "pd-eso",
                   "--no-mcap", "--rerun", "off", "--out", out]
        subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
        return json.loads((Path(out) / "summary.json").read_text())["wall_time_s"]


def main() -> None:
    binary = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "target" / "release" / "ballbot")
    repetitions = 5
    runs = [simulate() for _ in range(repetitions)]
    total = statistics.median(r[0] for r in runs)
    steps = statistics.median(r[1] for r in runs)
    built_in = statistics.median(in_process(binary) for _ in range(repetitions))
    print(f"simulate, Python PD-ESO:            {total:.3f} s (lockstep wall time; its steps alone {steps:.3f} s)")
    print(f"ballbot run --in-process, built-in: {built_in:.3f} s (lockstep wall time)")
    print(f"ratio {total / built_in:.2f}x; without the Python steps {(total - steps) / built_in:.2f}x")
    write_record("simulate_vs_in_process", "python3 python/bench/simulate_vs_in_process.py", {
        "runs": str(repetitions),
        "simulate_s": f"{total:.3f}",
        "steps_s": f"{steps:.3f}",
        "in_process_s": f"{built_in:.3f}",
        "ratio": f"{total / built_in:.1f}",
        "ratio_without_steps": f"{(total - steps) / built_in:.1f}",
    })


if __name__ == "__main__":
    main()
