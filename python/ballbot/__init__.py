"""Write a ballbot controller in Python.

A controller is any object with a ``step(inp)`` method. Every lockstep step it gets an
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
keep running between steps.
"""

from collections.abc import Sequence

from ballbot._ballbot import PROTOCOL_VERSION, Input, JoinError, Output, run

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
