"""The base of every controller FMU: the controller interface, read and published in one place.

A controller wrapper names its ``parameter_set`` and its ``law`` (the numerics' model factory,
initial state and guarded step over :class:`~fmus.numerics.dp_control.ControllerInputs`); this
base declares the interface (:data:`fmus.interfaces.CONTROLLER`, with the wrapper's own words
for some groups and any extra diagnostics), builds the model at initialization, runs one
sample per step and publishes the outputs. No equation lives here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..fmi.slave import SuiteSlave
from ..interfaces import CONTROLLER, Interface
from ..interfaces import ControllerSignals as S
from ..numerics.dp_control import ControllerInputs, ControllerOutputs

__all__ = ["ControllerSlave", "Law"]

Law = tuple[Callable[[Any], Any], Callable[[], Any], Callable[..., tuple[Any, ControllerOutputs]]]
"""(model from parameters, initial state, sample(model, state, inputs, dt) -> (state, outputs))."""


class ControllerSlave(SuiteSlave):
    """A DP controller: the controller interface over a law of the numerics."""

    interface: ClassVar[Interface] = CONTROLLER

    @classmethod
    def law(cls) -> Law:
        """The numerics behind this wrapper (a subclass names them)."""
        raise NotImplementedError

    def _inputs(self) -> ControllerInputs:
        read = self.read
        return ControllerInputs(
            pose_meas=np.array(read(S.pose_meas), dtype=float),
            velocity_meas=np.array(read(S.velocity_meas), dtype=float),
            tau_c=np.array(read(S.tau_c), dtype=float),
            reference_pose=np.array(read(S.reference_pose), dtype=float),
            reference_velocity=np.array(read(S.reference_velocity), dtype=float),
            gnss_ok=bool(self.values["gnss_ok"]),
        )

    def setup(self, start_time: float) -> None:
        self._publish_outputs = self.publisher(S.lyapunov, S.tau_cmd, S.error, S.estimate)
        from_params, init, self._sample = self.law()
        assert self.parameter_set is not None
        self._model = from_params(self.parameters(self.parameter_set))
        self._state = init()
        # Outputs at initialization from the start inputs; the filters and the observer start
        # at the first step's inputs (a start value is no measurement).
        _, out = self._sample(self._model, self._state, self._inputs(), 0.0)
        self.publish_outputs(out)

    def advance(self, current_time: float, step_size: float) -> None:
        self._state, out = self._sample(self._model, self._state, self._inputs(), step_size)
        self.publish_outputs(out)

    def publish_outputs(self, out: ControllerOutputs) -> None:
        """Publish a sample's outputs (a wrapper with extra outputs extends this)."""
        self._publish_outputs(out.lyapunov, out.tau_cmd, out.error, out.estimate)
