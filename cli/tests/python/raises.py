"""Test controller: PD-ESO whose step raises ValueError at simulated time 1 s (only that step,
so the process the supervisor restarts does not fail again)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso


class Raises(PdEso):
    def step(self, inp):
        if 1.0 <= inp.time < 1.0 + inp.period:
            raise ValueError("deliberate failure")
        return super().step(inp)


if __name__ == "__main__":
    ballbot.run(Raises())
