"""``ThrustAllocator``: τ_cmd to jet thrusts and angles, with the TUL heuristic (FMI 2.0 slave).

A thin pythonfmu wrapper: its interface is :data:`fmus.interfaces.ALLOCATOR`; it reads the
parameters into :class:`~fmus.numerics.allocation.AllocatorParams` at initialization, and at
each step calls :func:`fmus.numerics.allocation.step` on the current inputs and publishes its
outputs. Interface table: ``fmus/allocator/README.md``.
"""

from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from ..fmi.slave import SuiteSlave
from ..interfaces import ALLOCATOR
from ..interfaces import AllocatorSignals as S
from ..numerics import allocation

__all__ = ["ThrustAllocator"]


class ThrustAllocator(SuiteSlave):
    """Pseudo-inverse thrust allocation over the available jets, with the TUL heuristic."""

    description = (
        "Thrust allocator of Vereniki: pseudo-inverse allocation over the available jets, "
        "Thrust Upper Limit heuristic, direction-preserving saturation, parasitic-thrust reduction"
    )
    initial_dependencies = allocation.INITIAL_DEPENDENCIES
    parameter_set = allocation.AllocatorParams
    interface = ALLOCATOR

    def setup(self, start_time: float) -> None:
        self._publish = self.publisher(S.jet_thrust_cmd, S.jet_angle_cmd, S.tul, S.tau_alloc)
        self._model = allocation.AllocatorModel.from_params(
            self.parameters(allocation.AllocatorParams)
        )
        inputs = self._inputs()
        allocation.check_inputs(inputs)
        state = allocation.initial_state(self._model, inputs.jet_angle)
        self._state = self._allocate(state, inputs, latch=False)

    def advance(self, current_time: float, step_size: float) -> None:
        self._state = self._allocate(self._state, self._inputs(), latch=True)

    def _inputs(self) -> allocation.AllocatorInputs:
        return allocation.AllocatorInputs.of(
            self.read(S.tau_cmd),
            self.read(S.pose_meas),
            self.read(S.reference),
            self.read(S.jet_ok),
            self.read(S.jet_angle),
        )

    def _allocate(
        self, state: allocation.AllocatorState, inputs: allocation.AllocatorInputs, latch: bool
    ) -> allocation.AllocatorState:
        new_state, out = allocation.step(self._model, state, inputs, latch=latch)
        if out.warning is not None:
            self.log(f"{self.instance_name}: {out.warning}", Fmi2Status.warning)
        self._publish(
            out.thrust_cmd, out.angle_cmd, (out.p, out.limit, out.distance), out.tau_alloc
        )
        return new_state
