"""The robot's model: the same Rust code as ``ballbot model`` (the ``model`` crate and the
built-in laws' yaw design), NumPy in and out.

``Params()`` is the paper's robot (Table 1); ``Params(m_a=5.5)`` overrides fields by the names
of a scenario's ``[params]``, and a controller gets the run's robot as ``inp.params``. With
``q = [x, y, phi_x, phi_y, phi_z]`` [m, rad], its rates ``dq`` and wheel torques ``tau``
[N m], the 3D model reads ``M(q) q'' + N(q, q') = J(q)^T tau`` (Eq. 9)::

    import numpy as np
    from ballbot import model

    p = model.Params(m_a=5.5)
    A, B = model.linearize_upright(p)  # x = [q, q'], wheel torques (Eq. 97)
    K = model.lqr(A, B, np.diag([5, 5, 9, 9, 3, 5, 5, 9, 9, 3.0]), np.diag([3, 3, 3.0]))
    tau_v = np.linalg.solve(model.omega(p), -K @ x)  # virtual torques of the LQR's answer

The signatures are in ``model.pyi`` beside this file.
"""

from ballbot import _ballbot

__all__ = [
    "Params",
    "energy",
    "input_matrix",
    "linearize_upright",
    "lqr",
    "mass_matrix",
    "nonlinear",
    "omega",
    "planar",
    "qdd",
    "yaw_lqg",
    "yaw_model",
]

globals().update({name: getattr(_ballbot.model, name) for name in __all__})
