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

:func:`simulate` runs a scenario in this process with the controller (the in-process runner
of ``ballbot run --in-process``) and returns a :class:`Run` of NumPy arrays; :mod:`ballbot.model`
is the robot's model (``inp.params`` is the run's robot) to design gains with; an
:class:`Input` made with keyword arguments tests a ``step`` without any run.

Started by the supervisor (a scenario's ``[controller] exec``, ``ballbot swap --exec``), the
controller finds its run in the environment; started by hand, pass ``--run <run-id>`` and make
it active with ``ballbot swap <run-id> --to <instance>``. A complete law is
``examples/python/pd_eso.py``.

:data:`PROTOCOL_VERSION` (int) is the controller protocol version this package speaks; the
supervisor refuses any other with a :class:`JoinError`. A ``step`` that returns something else
than a command raises :class:`ProtocolError` (a TypeError); a failing bus :class:`BusError`.
While :func:`run` serves, SIGINT and
SIGTERM end it (it returns None) instead of raising KeyboardInterrupt; other Python threads
keep running between steps. SIGUSR2 prints where the controller is (:mod:`faulthandler`): the
supervisor sends it to a controller that hangs, before it kills it.
"""

import faulthandler
import os
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ballbot import model
from ballbot._ballbot import (
    PROTOCOL_VERSION,
    BusError,
    Input,
    JoinError,
    Output,
    ProtocolError,
    RunError,
)
from ballbot._ballbot import run as _serve
from ballbot._ballbot import simulate as _simulate

__all__ = [
    "PROTOCOL_VERSION",
    "BusError",
    "Controller",
    "Input",
    "JoinError",
    "Output",
    "ProtocolError",
    "Run",
    "RunError",
    "model",
    "run",
    "simulate",
]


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


def _as_controller(controller: Any) -> Any:
    """``controller``, a plain function ``f(inp)`` wrapped as an object with ``step``."""
    if not hasattr(controller, "step") and callable(controller):
        return _Function(controller)
    return controller


@dataclass(frozen=True)
class Run:
    """A run of :func:`simulate`: one row per step ``k = 0 .. steps`` (step 0 included), as
    the run's samples carry them."""

    t: npt.NDArray[np.float64]
    """Simulated time ``t_k = k T`` [s], shape (n,)."""
    q: npt.NDArray[np.float64]
    """True ``q = [x, y, phi_x, phi_y, phi_z]`` (``/truth``) [m, rad], shape (n, 5)."""
    dq: npt.NDArray[np.float64]
    """True ``q'``, shape (n, 5)."""
    tau: npt.NDArray[np.float64]
    """Wheel torques applied over ``[t_{k-1}, t_k]`` (``/truth``) [N m], shape (n, 3)."""
    tau_v: npt.NDArray[np.float64]
    """Virtual torques applied over ``[t_{k-1}, t_k]`` (zero at step 0) [N m], shape (n, 3)."""
    energy: npt.NDArray[np.float64]
    """Total mechanical energy (``/truth``) [J], shape (n,)."""
    q_ref: npt.NDArray[np.float64]
    """Reference ``q_r``, shape (n, 5)."""
    dq_ref: npt.NDArray[np.float64]
    """Reference ``q_r'``, shape (n, 5)."""
    ddq_ref: npt.NDArray[np.float64]
    """Reference ``q_r''``, shape (n, 5)."""
    tau_ff: npt.NDArray[np.float64]
    """Feedforward virtual torques of the reference [N m], shape (n, 3)."""
    q_hat: npt.NDArray[np.float64]
    """Estimated ``q``, shape (n, 5)."""
    dq_hat: npt.NDArray[np.float64]
    """Estimated ``q'``, shape (n, 5)."""
    disturbance: npt.NDArray[np.float64]
    """The ESO's total disturbances ``[f_x, f_phi_y, f_y, f_phi_x]``, shape (n, 4)."""
    summary: dict[str, Any]
    """The run's summary, the fields of ``summary.json`` (steps, faults, metrics, ...)."""


def simulate(
    controller: "Controller | Callable[[Input], Output | Sequence[float]]",
    scenario: "str | os.PathLike[str]",
    duration: float | None = None,
    *,
    mcap: "str | os.PathLike[str] | None" = None,
) -> Run:
    """Runs the scenario file ``scenario`` in this process with ``controller`` commanding.

    The same stages and lockstep as ``ballbot run --in-process``, with ``controller`` in place
    of the scenario's ``[controller]``: each ``step`` gets the input it would get in its own
    process (the run's ``[safety]`` filter applies to its answers), so the run is bit-identical
    to the scenario run with this controller as a process. ``duration`` [s] replaces the
    scenario's; ``mcap`` records the run there as ``ballbot run`` records ``run.mcap``.
    The exception a ``step`` raises propagates (with a note naming the step); a run that
    cannot complete raises :class:`RunError`; a bad scenario a ValueError.
    """
    return Run(**_simulate(_as_controller(controller), scenario, duration, mcap=mcap))


def run(
    controller: "Controller | Callable[[Input], Output | Sequence[float]]",
    *,
    run: str | None = None,
    connect: str | None = None,
    key: str | None = None,
    protocol_version: int = PROTOCOL_VERSION,
    describe: str | None = None,
) -> None:
    """Serves ``controller`` (an object with ``step(inp)``, or a function ``f(inp)``) in a run.

    ``connect="tcp/ADDR:PORT"`` joins a run on another host started with ``ballbot run S
    --listen tcp/ADDR:PORT``, with the run ``key`` it printed (else ``BALLBOT_RUN_KEY``).
    Otherwise it joins the run given by ``run``, else by ``--run <run-id>`` (or ``--connect``)
    on the command line (attach:
    a standby until ``ballbot swap <run-id> --to <instance>``), else by the environment the
    supervisor set when it started this process; says it speaks ``protocol_version``; and
    serves every step until the supervisor stops it (then it returns None). ``describe`` is
    what ``ballbot ps`` shows (the command line by default). A refused join raises
    :class:`JoinError`; an exception of ``step`` propagates (after the step was reported).
    """
    # A step that hangs never returns to Python's own signal handling; faulthandler writes the
    # stack from the signal handler itself.
    faulthandler.register(signal.SIGUSR2, all_threads=False)
    _serve(
        _as_controller(controller),
        run=run,
        connect=connect,
        key=key,
        protocol_version=protocol_version,
        describe=describe,
    )
