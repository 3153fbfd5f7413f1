"""PD-ESO tilt law with LQG yaw, the built-in `pd-eso` law in Python (same arithmetic).

The yaw gains are designed at the first step on the run's robot (`inp.params`, Table 1 with
the scenario's `[params]`) by `ballbot.model.yaw_lqg`, the built-in law's own design."""

import ballbot
from ballbot import model

KP1, KD1, KP2, KD2 = 1.0, 1.77, 10.3, 2.6  # PD gains of both tilt planes (Eq. 95-96)
K_I = 30.0  # yaw integral gain
# (position index, tilt index, torque index, mirror) of the xz and yz planes.
PLANES = ((0, 3, 1, 1.0), (1, 2, 0, -1.0))


class PdEso(ballbot.Controller):
    def __init__(self):
        self.w = 0.0  # yaw integral (a shift of the yaw reference) [rad]
        self.k_yaw = None  # yaw LQR gain [K1, K2], designed at the first step
        self.b_yaw = None  # yaw input gain b of phi_z'' = b tau_z

    def design(self, inp):
        """The yaw LQR of Eq. 79 for the run's robot, sampled at the run's period."""
        self.k_yaw, self.b_yaw = model.yaw_lqg(inp.params, k_i=K_I, period=inp.period)

    def yaw(self, inp):
        e = inp.q_hat[4] - inp.q_ref[4]
        de = inp.dq_hat[4] - inp.dq_ref[4]
        return -self.k_yaw[0] * (e + self.w) - self.k_yaw[1] * de + inp.ddq_ref[4] / self.b_yaw, e

    def step(self, inp):
        if self.k_yaw is None:
            self.design(inp)
        if inp.taking_over:  # bumpless: reproduce the yaw torque the plant is holding
            self.w = 0.0
            self.w = (self.yaw(inp)[0] - inp.applied_tau_v[2]) / self.k_yaw[0]
        q, dq, q_r, dq_r = inp.q_hat, inp.dq_hat, inp.q_ref, inp.dq_ref
        tau = [0.0, 0.0, 0.0]
        for pos, tilt, torque, m in PLANES:
            e_pos, de_pos = q[pos] - q_r[pos], dq[pos] - dq_r[pos]
            e_tilt, de_tilt = q[tilt] - q_r[tilt], dq[tilt] - dq_r[tilt]
            tau[torque] = -(m * (KP1 * e_pos + KD1 * de_pos) + KP2 * e_tilt + KD2 * de_tilt)
        tau[2], e = self.yaw(inp)
        self.w += inp.period * K_I * e
        return tau


if __name__ == "__main__":
    ballbot.run(PdEso())
