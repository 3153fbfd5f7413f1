"""Type hints of ``ballbot.model`` (the extension's submodule ``ballbot._ballbot.model``)."""

from typing import Any

import numpy as np
import numpy.typing as npt

_Array = npt.NDArray[np.float64]
_Floats = npt.ArrayLike

class Params:
    """The robot's parameters (Table 1); keyword arguments override fields by name."""

    m_a: float
    j_ax: float
    j_ay: float
    j_az: float
    m_b: float
    j_b: float
    r_b: float
    j_w: float
    r_w: float
    l: float
    alpha_deg: float
    beta_deg: float
    g: float
    def __init__(self, **fields: float) -> None: ...
    def to_dict(self) -> dict[str, float]: ...
    def __eq__(self, other: Any) -> bool: ...

def mass_matrix(p: Params, q: _Floats) -> _Array: ...
def nonlinear(p: Params, q: _Floats, dq: _Floats) -> _Array: ...
def input_matrix(p: Params, q: _Floats) -> _Array: ...
def qdd(p: Params, q: _Floats, dq: _Floats, tau: _Floats) -> _Array: ...
def energy(p: Params, q: _Floats, dq: _Floats) -> float: ...
def omega(p: Params) -> _Array: ...
def linearize_upright(p: Params) -> tuple[_Array, _Array]: ...
def lqr(a: _Floats, b: _Floats, q: _Floats, r: _Floats) -> _Array: ...
def planar(
    p: Params, plane: str, phi: float = 0.0, dphi: float = 0.0
) -> tuple[_Array, _Array, _Array]: ...
def yaw_model(p: Params) -> tuple[float, float]: ...
def yaw_lqg(
    p: Params,
    q: tuple[float, float] = (0.7, 0.7),
    r: float = 0.01,
    k_i: float = 30.0,
    period: float = 1e-3,
) -> tuple[_Array, float]: ...
