"""PD-ESO with LQG yaw (the built-in `pd-eso`, Eq. 95-96 and 79-81) as a pythonfmu3 controller
FMU for cli/tests/fmu_controller.rs: plain Python, the arithmetic of examples/python/pd_eso.py.
Inputs are the estimate, the reference, the applied virtual torques and `taking_over`; outputs
the virtual torques `tau_x`, `tau_y`, `tau_z`. The yaw gains are parameters (the test sets the
built-in law's own design for the run's robot)."""
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64

STATE = ["x", "y", "phi_x", "phi_y", "phi_z"]
KP1, KD1, KP2, KD2 = 1.0, 1.77, 10.3, 2.6  # PD gains of both tilt planes (Eq. 95-96)
# (position index, tilt index, torque index, mirror) of the xz and yz planes.
PLANES = ((0, 3, 1, 1.0), (1, 2, 0, -1.0))
OUT = ["tau_x", "tau_y", "tau_z"]


class PdEsoFmu(Fmi3Slave):
    author = "ballbot tests"
    description = "PD-ESO with LQG yaw"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        names = [s for s in STATE] + ["d" + s for s in STATE]
        names += [s + "_ref" for s in STATE] + ["d" + s + "_ref" for s in STATE]
        names += ["dd" + s + "_ref" for s in STATE] + ["applied_tau_z", "taking_over"]
        for name in names:
            setattr(self, name, 0.0)
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        for name, start in (("k_yaw_1", 0.0), ("k_yaw_2", 0.0), ("b_yaw", 1.0), ("k_i", 30.0)):
            setattr(self, name, start)
            self.register_variable(Float64(name, causality=Fmi3Causality.parameter,
                                           variability=Fmi3Variability.tunable, start=start))
        for name in OUT:
            setattr(self, name, 0.0)
            self.register_variable(Float64(name, causality=Fmi3Causality.output))
        self.w = 0.0  # yaw integral (a shift of the yaw reference) [rad]

    def q(self, prefix, suffix=""):
        return [getattr(self, prefix + s + suffix) for s in STATE]

    def yaw(self):
        e = self.phi_z - self.phi_z_ref
        de = self.dphi_z - self.dphi_z_ref
        tau = -self.k_yaw_1 * (e + self.w) - self.k_yaw_2 * de + self.ddphi_z_ref / self.b_yaw
        return tau, e

    def do_step(self, current_time, step_size):
        if self.taking_over != 0.0:  # bumpless: reproduce the yaw torque the plant is holding
            self.w = 0.0
            self.w = (self.yaw()[0] - self.applied_tau_z) / self.k_yaw_1
        q, dq = self.q(""), self.q("d")
        q_r, dq_r = self.q("", "_ref"), self.q("d", "_ref")
        tau = [0.0, 0.0, 0.0]
        for pos, tilt, torque, m in PLANES:
            e_pos, de_pos = q[pos] - q_r[pos], dq[pos] - dq_r[pos]
            e_tilt, de_tilt = q[tilt] - q_r[tilt], dq[tilt] - dq_r[tilt]
            tau[torque] = -(m * (KP1 * e_pos + KD1 * de_pos) + KP2 * e_tilt + KD2 * de_tilt)
        tau[2], e = self.yaw()
        self.w += step_size * self.k_i * e
        self.tau_x, self.tau_y, self.tau_z = tau
        return True
