"""Toy FMU for the master's tests: ``y = k * u + b`` whenever it is read (a direct
feedthrough, in initialization mode too): what the initial exchange sees at once."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class ToyAffine(Fmi2Slave):
    """An affine map with direct feedthrough, also in initialization mode."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.b, self.u = 1.0, 0.0, 0.0
        for name in ("k", "b"):
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
            )
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(
            Real("y", causality=Fmi2Causality.output, getter=lambda: self.k * self.u + self.b)
        )

    def do_step(self, current_time, step_size):
        return True


globals().setdefault("_pythonfmu_findclass_pins", []).append(globals())
