"""Test controller: PD-ESO that answers NaN torques at the step at simulated time 1 s (one step)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso


class Nan(PdEso):
    def step(self, inp):
        tau = super().step(inp)
        return [float("nan")] * 3 if 1.0 <= inp.time < 1.0 + inp.period else tau


if __name__ == "__main__":
    ballbot.run(Nan())
