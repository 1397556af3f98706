"""``BacksteppingController``: the paper's backstepping DP controller (case A and B) as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.backstepping`: it declares the interface of
``shared/spec/interfaces.md``, reads the parameters into
:class:`~fmus.numerics.backstepping.ControllerParams` at initialization and, at each step, runs
one controller sample on the inputs it was given. Interface table: ``fmus/controller/README.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..fmi.slave import SuiteSlave, Var, vector_vars
from ..numerics import backstepping as bs
from ..numerics.parameters import ParamSet

__all__ = ["BacksteppingController"]

_POSE, _VEL, _LOAD = ("x", "y", "psi"), ("u", "v", "r"), ("Fx", "Fy", "Nz")
_POSE_UNITS, _VEL_UNITS, _LOAD_UNITS = ("m", "m", "rad"), ("m/s", "m/s", "rad/s"), ("N", "N", "N.m")
_ESTIMATE = (*_POSE, *_VEL, "bx", "by", "bn")
_ESTIMATE_UNITS = (*_POSE_UNITS, *_VEL_UNITS, "N", "N", "N.m")

POSE_MEAS = tuple(f"pose_meas.{a}" for a in _POSE)
VELOCITY_MEAS = tuple(f"velocity_meas.{a}" for a in _VEL)
TAU_C = tuple(f"tau_c.{a}" for a in _LOAD)
REF_POSE = tuple(f"reference.{a}" for a in _POSE)
REF_VELOCITY = tuple(f"reference.{a}" for a in _VEL)


class BacksteppingController(SuiteSlave):
    """Backstepping DP controller of Tsopelakos et al., case A (7a) or B (7b), optional EKF."""

    description = (
        "Backstepping dynamic-positioning controller for Vereniki (case A: first-order, "
        "case B: second-order force dynamics), with an optional EKF observer"
    )
    parameter_set: ClassVar[type[ParamSet] | None] = bs.ControllerParams

    @classmethod
    def interface(cls) -> list[Var]:
        return (
            vector_vars("pose_meas", _POSE, "input", "measured pose in {{I}}: {axis}", _POSE_UNITS)
            + vector_vars(
                "velocity_meas", _VEL, "input", "measured body velocity: {axis}", _VEL_UNITS
            )
            + vector_vars(
                "tau_c", _LOAD, "input", "actual control load on G, {{B}}: {axis}", _LOAD_UNITS
            )
            + vector_vars(
                "reference", _POSE, "input", "reference pose in {{I}} (target): {axis}", _POSE_UNITS
            )
            + vector_vars("reference", _VEL, "input", "reference body velocity: {axis}", _VEL_UNITS)
            + [Var("gnss_ok", bool, "input", "GNSS position valid (observer fuses it)", start=True)]
            + vector_vars(
                "tau_cmd",
                _LOAD,
                "output",
                "commanded load tau_c,des to the allocator (7c): {axis}",
                _LOAD_UNITS,
            )
            + vector_vars(
                "error",
                _POSE,
                "output",
                "tracking error (psi_e wrapped to (-pi, pi]): {axis}",
                _POSE_UNITS,
            )
            + [Var("lyapunov", float, "output", "Lyapunov function V_f of (34), diagnostics")]
            + vector_vars(
                "estimate",
                _ESTIMATE,
                "output",
                "pose, velocity and bias the law uses (observer, or measurement): {axis}",
                _ESTIMATE_UNITS,
            )
        )

    def _inputs(self) -> bs.ControllerInputs:
        return bs.ControllerInputs(
            pose_meas=np.array(self.read(POSE_MEAS), dtype=float),
            velocity_meas=np.array(self.read(VELOCITY_MEAS), dtype=float),
            tau_c=np.array(self.read(TAU_C), dtype=float),
            reference_pose=np.array(self.read(REF_POSE), dtype=float),
            reference_velocity=np.array(self.read(REF_VELOCITY), dtype=float),
            gnss_ok=bool(self.values["gnss_ok"]),
        )

    def _law(self) -> tuple[Callable[[Any], Any], Callable[[], Any], Callable[..., Any]]:
        """The numerics behind this wrapper: (model from parameters, initial state, sample)."""
        return bs.ControllerModel.from_params, bs.controller_init, bs.control_step

    def setup(self, start_time: float) -> None:
        self._publish_outputs = self.publisher(
            "lyapunov", ("tau_cmd", _LOAD), ("error", _POSE), ("estimate", _ESTIMATE)
        )
        from_params, init, self._sample = self._law()
        assert self.parameter_set is not None
        self._model = from_params(self.parameters(self.parameter_set))
        self._state = init()
        # Outputs at initialization from the start inputs; the filters and the observer start
        # at the first step's inputs (a start value is no measurement).
        _, out = self._sample(self._model, self._state, self._inputs(), 0.0)
        self._publish(out)

    def advance(self, current_time: float, step_size: float) -> None:
        self._state, out = self._sample(self._model, self._state, self._inputs(), step_size)
        self._publish(out)

    def _publish(self, out: bs.ControllerOutputs) -> None:
        self._publish_outputs(out.lyapunov, out.tau_cmd, out.error, out.estimate)
