"""Type hints of the extension module ``ballbot._ballbot`` (see ``ballbot``)."""

from typing import Any

import numpy as np
import numpy.typing as npt

PROTOCOL_VERSION: int

class JoinError(RuntimeError): ...

class Input:
    step: int
    time: float
    period: float
    theta_max: float
    tau_max: float
    taking_over: bool
    q_hat: npt.NDArray[np.float64]
    dq_hat: npt.NDArray[np.float64]
    disturbance: npt.NDArray[np.float64]
    q_ref: npt.NDArray[np.float64]
    dq_ref: npt.NDArray[np.float64]
    ddq_ref: npt.NDArray[np.float64]
    tau_ff: npt.NDArray[np.float64]
    applied_tau_v: npt.NDArray[np.float64]
    omega: npt.NDArray[np.float64]

class Output:
    def __init__(
        self,
        tau_v: Sequence[float],
        flags: int = 0,
        nominal_tau_v: Sequence[float] | None = None,
        barrier: float | None = None,
    ) -> None: ...
    @property
    def tau_v(self) -> list[float]: ...
    @property
    def flags(self) -> int: ...
    @property
    def nominal_tau_v(self) -> list[float] | None: ...
    @property
    def barrier(self) -> float | None: ...

def run(
    controller: Any,
    *,
    run: str | None = None,
    protocol_version: int = ...,
    describe: str | None = None,
) -> None: ...
