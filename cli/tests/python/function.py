"""Test controller: the PD-ESO port passed to ballbot.run as a plain function (a bound method)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso

if __name__ == "__main__":
    ballbot.run(PdEso().step)
