"""Test controller: PD-ESO that sleeps 0.5 s in the step at simulated time 1 s (only that step,
so the process the supervisor restarts for the missed deadline does not sleep again)."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso


class Sleepy(PdEso):
    def step(self, inp):
        if 1.0 <= inp.time < 1.0 + inp.period:
            time.sleep(0.5)
        return super().step(inp)


if __name__ == "__main__":
    ballbot.run(Sleepy())
