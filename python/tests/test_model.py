"""``ballbot.model`` against ``ballbot model`` (the same Rust code) and physics invariants."""

import numpy as np
import pytest
from conftest import Q_LQR, R_LQR, ballbot_model

from ballbot import model

# Another robot than Table 1: heavier and taller body, other wheels and contact angle.
OTHER = {"m_a": 6.2, "j_ax": 0.31, "l": 0.62, "r_w": 0.06, "alpha_deg": 50.0, "j_az": 0.08}


def random_states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform([-2, -2, -0.3, -0.3, -np.pi], [2, 2, 0.3, 0.3, np.pi])
        yield q, rng.normal(0.0, 0.5, 5), rng.normal(0.0, 2.0, 3)


def close(a, b, tol=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.max(np.abs(a - b), initial=0.0) <= tol * max(1.0, np.max(np.abs(b))), (a, b)


@pytest.mark.parametrize("fields", [{}, OTHER], ids=["table-1", "other-robot"])
def test_model_functions_equal_ballbot_model_at_random_states(tmp, fields):
    p = model.Params(**fields)
    for q, dq, tau in random_states(3, seed=len(fields)):
        cli = ballbot_model(tmp, q, dq, tau, fields)
        close(model.mass_matrix(p, q), cli["M"])
        close(model.nonlinear(p, q, dq), cli["N"])
        close(model.input_matrix(p, q), cli["J"])
        close(model.qdd(p, q, dq, tau), cli["qdd"])
        close(model.energy(p, q, dq), cli["energy"])
        close(model.omega(p), cli["Omega"])
        for plane, tilt in (("xz", 3), ("yz", 2)):
            m, n, j = model.planar(p, plane, q[tilt], dq[tilt])
            close(m, cli["planar"][plane]["M"])
            close(n, cli["planar"][plane]["N"])
            close(j, cli["planar"][plane]["J"])
        close(model.yaw_model(p), [cli["planar"]["yaw"]["inertia"], cli["planar"]["yaw"]["gain"]])
    a, b = model.linearize_upright(p)
    close(model.lqr(a, b, np.diag(Q_LQR), np.diag(R_LQR)), cli["K_lqr"], tol=1e-9)
    k, b_yaw = model.yaw_lqg(p)
    close(k, cli["yaw_lqg"]["K"])
    close(b_yaw, cli["yaw_lqg"]["b"])


def test_the_mass_matrix_is_symmetric_positive_definite():
    for fields in ({}, OTHER):
        p = model.Params(**fields)
        for q, _, _ in random_states(50, seed=7):
            m = model.mass_matrix(p, q)
            assert np.array_equal(m, m.T)
            assert np.linalg.eigvalsh(m).min() > 0.0


def test_energy_is_conserved_with_zero_torque_by_qdd_integration():
    p = model.Params()
    q, dq = np.array([0.0, 0.0, 0.05, -0.08, 0.3]), np.array([0.1, -0.2, 0.3, 0.1, 0.5])
    x, h, zero = np.concatenate([q, dq]), 1e-3, np.zeros(3)

    def f(x):
        return np.concatenate([x[5:], model.qdd(p, x[:5], x[5:], zero)])

    e0 = model.energy(p, q, dq)
    for _ in range(500):  # RK4 over 0.5 s: the body falls, gaining speed, and loses no energy
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.hypot(x[2], x[3]) > 0.2, "the body must have fallen a good way"
    assert abs(model.energy(p, x[:5], x[5:]) - e0) < 1e-7 * abs(e0)
    # With torque, the energy changes: the check above can fail.
    y = np.concatenate([q, dq]) + h * np.concatenate([dq, model.qdd(p, q, dq, [1.0, 0, 0])])
    assert abs(model.energy(p, y[:5], y[5:]) - e0) > 1e-4


def test_the_lqr_closes_a_stable_loop_on_the_linearised_robot():
    for fields in ({}, OTHER):
        a, b = model.linearize_upright(model.Params(**fields))
        assert np.linalg.eigvals(a).real.max() > 0.0, "upright is unstable open loop"
        k = model.lqr(a, b, np.diag(Q_LQR), np.diag(R_LQR))
        assert k.shape == (3, 10)
        assert np.linalg.eigvals(a - b @ k).real.max() < 0.0


def test_params_overrides_change_the_robot():
    table_1 = model.Params()
    assert table_1 == model.Params(m_a=4.59) and table_1.m_a == 4.59
    assert model.Params(alpha_deg=50.0).alpha_deg == 50.0
    assert not np.allclose(model.omega(model.Params(alpha_deg=50.0)), model.omega(table_1))
    assert not np.allclose(model.omega(model.Params(beta_deg=110.0)), model.omega(table_1))
    a1, _ = model.linearize_upright(table_1)
    a2, _ = model.linearize_upright(model.Params(m_a=6.0))
    assert not np.allclose(a1, a2)
    assert set(table_1.to_dict()) == {
        "m_a", "j_ax", "j_ay", "j_az", "m_b", "j_b", "r_b", "j_w", "r_w", "l", "alpha_deg",
        "beta_deg", "g",
    }


def test_bad_params_and_arrays_are_named():
    with pytest.raises(TypeError, match="unknown field `mass`"):
        model.Params(mass=3.0)
    with pytest.raises(ValueError, match="`m_a` = -1 is invalid"):
        model.Params(m_a=-1.0)
    with pytest.raises(ValueError, match="q must be 5 floats"):
        model.mass_matrix(model.Params(), [0.0, 0.0])
    with pytest.raises(ValueError, match="B must have shape"):
        model.lqr(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match='plane must be "xz" or "yz"'):
        model.planar(model.Params(), "xy")
