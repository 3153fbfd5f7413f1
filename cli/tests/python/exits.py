"""Test controller: PD-ESO whose process exits with status 3 (no clean-up) at the step at
simulated time 1 s (only that step, so the process the supervisor restarts goes on)."""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso


class Exits(PdEso):
    def step(self, inp):
        if 1.0 <= inp.time < 1.0 + inp.period:
            os._exit(3)
        return super().step(inp)


if __name__ == "__main__":
    ballbot.run(Exits())
