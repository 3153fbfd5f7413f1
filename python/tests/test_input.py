"""``ballbot.Input`` made by hand: unit tests of a ``step`` (the examples') without a run."""

import numpy as np
import pytest
from pd_eso import KD2, KP2, PdEso

import ballbot
from ballbot import model


def test_an_input_is_made_with_keywords_and_defaults():
    p = model.Params(m_a=5.0)
    inp = ballbot.Input(step=20, q_hat=np.arange(5.0), applied_tau_v=(1, 2, 3), params=p)
    assert (inp.step, inp.time, inp.period, inp.taking_over) == (20, 0.02, 1e-3, False)
    assert np.array_equal(inp.q_hat, np.arange(5.0)) and inp.q_hat.dtype == np.float64
    assert np.array_equal(inp.applied_tau_v, [1.0, 2.0, 3.0])
    assert np.array_equal(inp.q_ref, np.zeros(5)) and inp.disturbance.shape == (4,)
    assert inp.params == p and np.array_equal(inp.omega, model.omega(p))
    assert ballbot.Input().params == model.Params()
    with pytest.raises(ValueError, match="q_ref must be 5 floats"):
        ballbot.Input(q_ref=[1.0, 2.0])
    with pytest.raises(ValueError, match="period must be > 0"):
        ballbot.Input(period=0.0)


def test_output_arrays():
    out = ballbot.Output(np.array([1.0, -2.0, 0.5]), nominal_tau_v=[1, 2, 3])
    assert isinstance(out.tau_v, np.ndarray) and np.array_equal(out.tau_v, [1.0, -2.0, 0.5])
    assert np.array_equal(out.nominal_tau_v, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="tau_v must be 3 floats"):
        ballbot.Output([1.0])


def test_pd_eso_answers_its_pd_law_on_a_tilt():
    law = PdEso()
    assert law.step(ballbot.Input()) == [0.0, 0.0, 0.0]
    tau = law.step(ballbot.Input(step=1, q_hat=[0, 0, 0, 0.01, 0], dq_hat=[0, 0, 0, 0.2, 0]))
    assert tau[1] == pytest.approx(-(KP2 * 0.01 + KD2 * 0.2)) and tau[0] == 0.0


def test_pd_eso_designs_its_yaw_on_the_runs_robot():
    for p in (model.Params(), model.Params(j_az=0.1, r_w=0.06)):
        law = PdEso()
        law.step(ballbot.Input(params=p))
        k, b = model.yaw_lqg(p)
        assert np.array_equal(law.k_yaw, k) and law.b_yaw == b
    assert not np.allclose(model.yaw_lqg(model.Params(j_az=0.1))[0], model.yaw_lqg(model.Params())[0])


def test_pd_eso_takes_over_without_a_jump_in_yaw():
    law = PdEso()
    inp = ballbot.Input(step=5, q_hat=[0, 0, 0, 0, 0.2], applied_tau_v=[0, 0, 0.7], taking_over=True)
    assert law.step(inp)[2] == pytest.approx(0.7, abs=1e-12)
