"""The PD-ESO example served to a run on another host: `connect=` and `key=` given in code
(``remote_pd_eso.py LOCATOR KEY``), not on the command line."""

import runpy
import sys

import ballbot

example = runpy.run_path("examples/python/pd_eso.py")
ballbot.run(example["PdEso"](), connect=sys.argv[1], key=sys.argv[2])
