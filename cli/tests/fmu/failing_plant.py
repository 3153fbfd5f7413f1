"""A pythonfmu3 plant FMU for cli/tests/fmu_import.rs that fails at a given step: it has the
plant's variables (wheel torques in, the state out), holds the state at its start, and at its
step `fail_at_step` fails inside fmi3DoStep as `failure` says:

- 0: do_step returns False, which pythonfmu3 reports as fmi3Discard;
- 1: do_step raises, which pythonfmu3 reports as fmi3Fatal;
- 2: the process crashes with a segmentation fault.

(pythonfmu3 has no way for do_step to return fmi3Error itself.)"""
import ctypes

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64

STATE = ["x", "y", "phi_x", "phi_y", "phi_z", "dx", "dy", "dphi_x", "dphi_y", "dphi_z"]


class FailingPlant(Fmi3Slave):
    author = "ballbot tests"
    description = "holds its state, fails at step fail_at_step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.steps = 0
        self.fail_at_step = 50.0
        self.failure = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for name in ["tau_1", "tau_2", "tau_3"]:
            setattr(self, name, 0.0)
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        for name in STATE:
            setattr(self, name, 0.0)
            self.register_variable(Float64(name, causality=Fmi3Causality.output))
        for name in ["fail_at_step", "failure"]:
            self.register_variable(Float64(name, causality=Fmi3Causality.parameter,
                                           variability=Fmi3Variability.fixed,
                                           start=getattr(self, name)))

    def do_step(self, current_time, step_size):
        self.steps += 1
        if self.steps != int(self.fail_at_step):
            return True
        if self.failure == 2:
            ctypes.string_at(0)
        if self.failure == 1:
            raise RuntimeError(f"failing as asked at step {self.steps}")
        return False
