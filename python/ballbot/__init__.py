"""Write a ballbot controller in Python.

A controller is any object with a ``step(inp)`` method, or a plain function ``f(inp)``.
Every lockstep step it gets an
:class:`Input` (the estimate, the reference, the torque applied over the last interval, the
period and limits) and returns an :class:`Output` or just the 3 virtual torques ``tau_v``
[N m]. :func:`run` serves it until the supervisor stops it::

    import ballbot

    class YawHold(ballbot.Controller):
        def step(self, inp):
            e = inp.q_hat[4] - inp.q_ref[4]
            de = inp.dq_hat[4] - inp.dq_ref[4]
            return [0.0, 0.0, -e - 0.1 * de]

    if __name__ == "__main__":
        ballbot.run(YawHold())  # `--run <run-id>` attaches to a live run

Started by the supervisor (a scenario's ``[controller] exec``, ``ballbot swap --exec``), the
controller finds its run in the environment; started by hand, pass ``--run <run-id>`` and make
it active with ``ballbot swap <run-id> --to <instance>``. A complete law is
``examples/python/pd_eso.py``.

:data:`PROTOCOL_VERSION` (int) is the controller protocol version this package speaks; the
supervisor refuses any other with a :class:`JoinError`. While :func:`run` serves, SIGINT and
SIGTERM end it (it returns None) instead of raising KeyboardInterrupt; other Python threads
keep running between steps. SIGUSR2 prints where the controller is (:mod:`faulthandler`): the
supervisor sends it to a controller that hangs, before it kills it.
"""

import faulthandler
import signal
from collections.abc import Callable, Sequence

from ballbot._ballbot import PROTOCOL_VERSION, Input, JoinError, Output
from ballbot._ballbot import run as _serve

__all__ = ["PROTOCOL_VERSION", "Controller", "Input", "JoinError", "Output", "run"]


class Controller:
    """Optional base class of a controller: subclass it and override :meth:`step`.

    :func:`run` accepts any object with a ``step`` method; this class only documents the
    interface.
    """

    def step(self, inp: Input) -> Output | Sequence[float]:
        """The command of one step: an :class:`Output`, or 3 floats ``tau_v`` [N m].

        Raising an exception fails the step: the supervisor's fallback commands it, the
        process ends (the exception propagates out of :func:`run`) and the supervisor may
        restart it, with ``inp.taking_over`` set at its first step.
        """
        raise NotImplementedError(f"{type(self).__name__}.step(inp) is not implemented")


class _Function:
    """A plain function ``f(inp)`` served as a controller."""

    def __init__(self, function: Callable[[Input], Output | Sequence[float]]):
        self.step = function


def run(
    controller: "Controller | Callable[[Input], Output | Sequence[float]]",
    *,
    run: str | None = None,
    protocol_version: int = PROTOCOL_VERSION,
    describe: str | None = None,
) -> None:
    """Serves ``controller`` (an object with ``step(inp)``, or a function ``f(inp)``) in a run.

    It joins the run given by ``run``, else by ``--run <run-id>`` on the command line (attach:
    a standby until ``ballbot swap <run-id> --to <instance>``), else by the environment the
    supervisor set when it started this process; says it speaks ``protocol_version``; and
    serves every step until the supervisor stops it (then it returns None). ``describe`` is
    what ``ballbot ps`` shows (the command line by default). A refused join raises
    :class:`JoinError`; an exception of ``step`` propagates (after the step was reported).
    """
    if not hasattr(controller, "step") and callable(controller):
        controller = _Function(controller)
    # A step that hangs never returns to Python's own signal handling; faulthandler writes the
    # stack from the signal handler itself.
    faulthandler.register(signal.SIGUSR2, all_threads=False)
    _serve(controller, run=run, protocol_version=protocol_version, describe=describe)
