"""``ballbot.simulate``: a run in this process with a Python controller, against the built-in
law and against the same controller run as a process."""

import sys

import numpy as np
import pytest
from conftest import Q_LQR, R_LQR, ROOT, ballbot_run, mcap_topic, scenario_variant
from pd_eso import PdEso

import ballbot
from ballbot import model

DURATION = 3.0
STEPS = int(DURATION / 1e-3) + 1


class Lqr3d(ballbot.Controller):
    """LQR-3D from scratch against the package: the gain designed on the run's robot."""

    def __init__(self):
        self.k_v = None  # Omega^-1 K: virtual torques of the state error

    def step(self, inp):
        if self.k_v is None:
            a, b = model.linearize_upright(inp.params)
            k = model.lqr(a, b, np.diag(Q_LQR), np.diag(R_LQR))
            self.k_v = np.linalg.solve(model.omega(inp.params), k)
        e = np.concatenate([inp.q_hat - inp.q_ref, inp.dq_hat - inp.dq_ref])
        return -(self.k_v @ e)


def test_a_python_lqr_follows_the_built_in_lqr_3d(tmp):
    scenario = ROOT / "scenarios" / "rest_to_rest.toml"
    run = ballbot.simulate(Lqr3d(), scenario, DURATION)
    assert run.q.shape == (STEPS, 5) and run.t.shape == (STEPS,) and run.t[0] == 0.0
    assert run.summary["steps"] == STEPS - 1 and run.summary["faults"] == 0
    built_in = ballbot_run(tmp, scenario, "lqr-3d", "--in-process", "--controller", "lqr-3d",
                           "--duration", str(DURATION))
    truth = mcap_topic(built_in / "run.mcap", "/truth")
    q = np.array([m.q for m in truth])
    assert q.shape == run.q.shape
    assert np.abs(run.q - q).max() < 1e-10
    assert np.abs(run.q[-1, :2]).max() > 0.01, "the robot moved towards the goal"


def test_simulate_is_the_same_controller_run_as_a_process_bit_for_bit(tmp):
    argv = [sys.executable, str(ROOT / "examples" / "python" / "pd_eso.py")]

    def with_exec(t):
        t["controller"]["exec"] = argv
        t["duration_s"] = DURATION
        t["params"] = {"m_a": 5.2, "l": 0.55}

    scenario = scenario_variant(tmp, "rest_to_rest", "pd_eso_exec", with_exec)
    run = ballbot.simulate(PdEso(), scenario, mcap=tmp / "simulated.mcap")
    process = ballbot_run(tmp, scenario, "multi-process")
    for file in (process / "run.mcap", tmp / "simulated.mcap"):
        truth = mcap_topic(file, "/truth")
        assert [m.step for m in truth] == list(range(STEPS))
        for name in ("q", "dq", "tau"):
            rows = np.array([getattr(m, name) for m in truth])
            assert np.array_equal(rows.view(np.uint64), getattr(run, name).view(np.uint64)), name
    commands = [mcap_topic(f, "/command") for f in (process / "run.mcap", tmp / "simulated.mcap")]
    assert [list(c.tau_v) for c in commands[0]] == [list(c.tau_v) for c in commands[1]]


@pytest.mark.parametrize("params", [{}, {"m_a": 5.5, "l": 0.6, "j_az": 0.09, "r_w": 0.06}])
def test_the_examples_reach_the_goal_on_any_robot(tmp, params):
    scenario = scenario_variant(tmp, "rest_to_rest", "robot", lambda t: t.update(params=params))
    for law in (PdEso(), Lqr3d()):
        run = ballbot.simulate(law, scenario)
        assert run.summary["time_to_goal_s"] is not None, (type(law).__name__, run.summary)
        assert run.summary["faults"] == 0
        assert np.linalg.norm(run.q[-1, :2] - [5.0, 5.0]) < 0.05


def test_a_failing_step_raises_its_own_exception_named_by_step():
    def fails_at_one_second(inp):
        if inp.time >= 1.0:
            raise ZeroDivisionError("boom")
        return [0.0, 0.0, 0.0]

    with pytest.raises(ZeroDivisionError, match="boom") as caught:
        ballbot.simulate(fails_at_one_second, ROOT / "scenarios" / "balance.toml", 2.0)
    assert "ballbot: the controller failed at step 1000" in caught.value.__notes__
    with pytest.raises(ballbot.ProtocolError, match="step\\(\\) returned list of 2"):
        ballbot.simulate(lambda inp: [0.0, 0.0], ROOT / "scenarios" / "balance.toml", 0.1)
    with pytest.raises(ValueError, match="cannot read scenario"):
        ballbot.simulate(PdEso(), ROOT / "scenarios" / "missing.toml")
