"""``ThrustAllocator``: τ_cmd to jet thrusts and angles, with the TUL heuristic (FMI 2.0 slave).

A thin pythonfmu wrapper: it declares the interface of ``shared/spec/interfaces.md``, reads the
parameters into :class:`~fmus.numerics.allocation.AllocatorParams` at initialization, and at
each step calls :func:`fmus.numerics.allocation.step` on the current inputs and publishes its
outputs. Interface table: ``fmus/allocator/README.md``.
"""

from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from ..fmi.slave import SuiteSlave, Var, vector_vars
from ..numerics import allocation
from ..numerics.parameters import JETS

__all__ = ["ThrustAllocator"]

_LOAD, _LOAD_UNITS = ("Fx", "Fy", "Nz"), ("N", "N", "N.m")
_XY = ("x", "y")

TAU_CMD = tuple(f"tau_cmd.{a}" for a in _LOAD)
POSE = tuple(f"pose_meas.{a}" for a in _XY)
REFERENCE = tuple(f"reference.{a}" for a in _XY)
JET_OK = tuple(f"jet_ok.{j}" for j in JETS)
JET_ANGLE = tuple(f"jet_angle.{j}" for j in JETS)


def _interface() -> list[Var]:
    inputs = (
        vector_vars("tau_cmd", _LOAD, "input", "commanded {axis} on G, in {{B}}", _LOAD_UNITS)
        + vector_vars("pose_meas", _XY, "input", "measured {axis} of G in {{I}}", "m")
        + vector_vars(
            "reference", _XY, "input", "target-circle centre {axis}_R in {{I}} (TUL)", "m"
        )
        + vector_vars(
            "jet_ok", JETS, "input", "jet {axis} available (false: not allocated)", kind=bool
        )
        + vector_vars(
            "jet_angle", JETS, "input", "actual angle of jet {axis} (parasitic_reduction)", "rad"
        )
    )
    outputs = (
        vector_vars(
            "jet_thrust_cmd", JETS, "output", "thrust command of jet {axis}, <= tul.limit", "N"
        )
        + vector_vars(
            "jet_angle_cmd", JETS, "output", "angle command of jet {axis}, in (-pi, pi]", "rad"
        )
        + [
            Var("tul.p", float, "output", "TUL factor p in [0, 1] (1 with tul.enabled false)"),
            Var("tul.limit", float, "output", "thrust limit p*thrust_max of every jet", "N"),
            Var("tul.distance", float, "output", "distance d from pose_meas to reference", "m"),
        ]
        + vector_vars(
            "tau_alloc", _LOAD, "output", "allocated {axis}: B*f of the commands", _LOAD_UNITS
        )
    )
    return inputs + outputs


class ThrustAllocator(SuiteSlave):
    """Pseudo-inverse thrust allocation over the available jets, with the TUL heuristic."""

    description = (
        "Thrust allocator of Vereniki: pseudo-inverse allocation over the available jets, "
        "Thrust Upper Limit heuristic, direction-preserving saturation, parasitic-thrust reduction"
    )
    parameter_set = allocation.AllocatorParams

    @classmethod
    def interface(cls) -> list[Var]:
        return _interface()

    def setup(self, start_time: float) -> None:
        self._publish = self.publisher(
            ("jet_thrust_cmd", JETS),
            ("jet_angle_cmd", JETS),
            "tul.p",
            "tul.limit",
            "tul.distance",
            ("tau_alloc", _LOAD),
        )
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
            self.read(TAU_CMD),
            self.read(POSE),
            self.read(REFERENCE),
            self.read(JET_OK),
            self.read(JET_ANGLE),
        )

    def _allocate(
        self, state: allocation.AllocatorState, inputs: allocation.AllocatorInputs, latch: bool
    ) -> allocation.AllocatorState:
        new_state, out = allocation.step(self._model, state, inputs, latch=latch)
        if out.warning is not None:
            self.log(f"{self.instance_name}: {out.warning}", Fmi2Status.warning)
        self._publish(out.thrust_cmd, out.angle_cmd, out.p, out.limit, out.distance, out.tau_alloc)
        return new_state
