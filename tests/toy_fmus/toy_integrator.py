"""Toy FMU for the master's tests: forward-Euler integrator, ``x += h * u`` at each step."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ToyIntegrator(Fmi2Slave):
    """x(t + h) = x(t) + h u(t)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.x = 0.0, 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.x += step_size * self.u
        return True


globals().setdefault("_pythonfmu_findclass_pins", []).append(globals())
