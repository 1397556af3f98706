"""Toy FMU for the master's tests: ``y`` is the time at the end of the last step (t0 at init)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ToySource(Fmi2Slave):
    """y(t) = t, published at the end of each step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.y = start_time

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
        return True


# pythonfmu 0.7 drops a reference to this module's dict per instance (see fmus/build.py).
globals().setdefault("_pythonfmu_findclass_pins", []).append(globals())
