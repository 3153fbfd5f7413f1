"""Type hints of the extension module ``ballbot._ballbot`` (see ``ballbot``)."""

import os
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt

from ballbot.model import Params

PROTOCOL_VERSION: int
model: ModuleType

class JoinError(RuntimeError): ...
class BusError(RuntimeError): ...
class ProtocolError(TypeError): ...
class RunError(RuntimeError): ...

class Input:
    def __init__(
        self,
        *,
        step: int = 0,
        time: float | None = None,
        q_hat: npt.ArrayLike | None = None,
        dq_hat: npt.ArrayLike | None = None,
        disturbance: npt.ArrayLike | None = None,
        q_ref: npt.ArrayLike | None = None,
        dq_ref: npt.ArrayLike | None = None,
        ddq_ref: npt.ArrayLike | None = None,
        tau_ff: npt.ArrayLike | None = None,
        applied_tau_v: npt.ArrayLike | None = None,
        period: float = 1e-3,
        theta_max: float = 0.1,
        tau_max: float = 10.0,
        params: Params | None = None,
        taking_over: bool = False,
    ) -> None: ...
    @property
    def step(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def period(self) -> float: ...
    @property
    def theta_max(self) -> float: ...
    @property
    def tau_max(self) -> float: ...
    @property
    def taking_over(self) -> bool: ...
    @property
    def params(self) -> Params: ...
    @property
    def q_hat(self) -> npt.NDArray[np.float64]: ...
    @property
    def dq_hat(self) -> npt.NDArray[np.float64]: ...
    @property
    def disturbance(self) -> npt.NDArray[np.float64]: ...
    @property
    def q_ref(self) -> npt.NDArray[np.float64]: ...
    @property
    def dq_ref(self) -> npt.NDArray[np.float64]: ...
    @property
    def ddq_ref(self) -> npt.NDArray[np.float64]: ...
    @property
    def tau_ff(self) -> npt.NDArray[np.float64]: ...
    @property
    def applied_tau_v(self) -> npt.NDArray[np.float64]: ...
    @property
    def omega(self) -> npt.NDArray[np.float64]: ...

class Output:
    def __init__(
        self,
        tau_v: npt.ArrayLike,
        flags: int = 0,
        nominal_tau_v: npt.ArrayLike | None = None,
        barrier: float | None = None,
    ) -> None: ...
    @property
    def tau_v(self) -> npt.NDArray[np.float64]: ...
    @property
    def flags(self) -> int: ...
    @property
    def nominal_tau_v(self) -> npt.NDArray[np.float64] | None: ...
    @property
    def barrier(self) -> float | None: ...

def run(
    controller: Any,
    *,
    run: str | None = None,
    connect: str | None = None,
    key: str | None = None,
    protocol_version: int = ...,
    describe: str | None = None,
) -> None: ...
def simulate(
    controller: Any,
    scenario: str | os.PathLike[str],
    duration: float | None = None,
    *,
    mcap: str | os.PathLike[str] | None = None,
    describe: str | None = None,
) -> dict[str, Any]: ...
