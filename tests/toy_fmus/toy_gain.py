"""Toy FMU for the master's tests: ``y = k * u``, computed at each step from the input set."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class ToyGain(Fmi2Slave):
    """A static gain with direct feedthrough at the step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.u, self.y = 1.0, 0.0, 0.0
        self.register_variable(
            Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.y = self.k * self.u

    def do_step(self, current_time, step_size):
        self.y = self.k * self.u
        return True


globals().setdefault("_pythonfmu_findclass_pins", []).append(globals())
