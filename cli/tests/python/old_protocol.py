"""Test controller: PD-ESO that announces the next protocol version, so the supervisor refuses
it (ballbot.JoinError naming both versions, exit status 1)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples" / "python"))

import ballbot
from pd_eso import PdEso

if __name__ == "__main__":
    ballbot.run(PdEso(), protocol_version=ballbot.PROTOCOL_VERSION + 1)
