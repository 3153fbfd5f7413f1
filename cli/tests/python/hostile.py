"""Test controller: PD-ESO that misbehaves from the step at simulated time 1 s on, in the way
named by its first argument:

- `short`: returns a list of 2 floats; `string`: returns "tau"; `none`: returns None;
  `nan`: returns 3 NaNs; `raises`: raises RuntimeError("boom"); `exits`: calls sys.exit(4);
  `hangs`: never returns.

With a second argument `once`, it misbehaves in that step only (so the process the supervisor
restarts, which starts after it, goes on); with `now`, in every step from its first (a swap to
it fails taking over); else in every step from 1 s on (so does its restart, and the run gives
up once the restarts are used up)."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso


def short(tau):
    return tau[:2]


def string(tau):
    return "tau"


def none(tau):
    return None


def nan(tau):
    return [float("nan")] * 3


def raises(tau):
    raise RuntimeError("boom")


def exits(tau):
    sys.exit(4)


def hangs(tau):
    while True:
        time.sleep(1.0)


class Hostile(PdEso):
    def __init__(self, misbehave, when):
        super().__init__()
        self.misbehave = misbehave
        self.when = when

    def step(self, inp):
        tau = super().step(inp)
        at_once = self.when == "now"
        once = self.when == "once"
        if at_once or inp.time >= 1.0 and (not once or inp.time < 1.0 + inp.period):
            return self.misbehave(tau)
        return tau


if __name__ == "__main__":
    kind = sys.argv[1]
    ballbot.run(Hostile(globals()[kind], when=sys.argv[2] if len(sys.argv) > 2 else None))
