"""``ModelBasedPidController``: the model-based PID the paper compares with (Table II) as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.pid`. Its inputs and outputs are the
backstepping controller's, name for name (``shared/spec/interfaces.md``), so a system swaps one
for the other by the FMU's ``source`` alone; its model parameters are the backstepping
controller's too. Interface table: ``fmus/controller/ModelBasedPidController.md``.
"""

from __future__ import annotations

import numpy as np

from ..fmi.slave import SuiteSlave, Var
from ..numerics import backstepping as bs
from ..numerics import pid
from .backstepping_controller import (
    POSE_MEAS,
    REF_POSE,
    REF_VELOCITY,
    TAU_C,
    VELOCITY_MEAS,
    BacksteppingController,
)

__all__ = ["ModelBasedPidController"]

_POSE, _LOAD = ("x", "y", "psi"), ("Fx", "Fy", "Nz")
_ESTIMATE = ("x", "y", "psi", "u", "v", "r", "bx", "by", "bn")

# What differs from the backstepping controller's interface: the words, never a name or unit.
_DESCRIPTIONS = {
    "tau_c": "actual control load on G, {{B}} (used by the observer only): {axis}",
    "tau_cmd": "commanded load -(q_hat + c_hat) + M_hat a_des, saturated, to the allocator: {axis}",
    "lyapunov": "quadratic error energy of the PD part [J], a diagnostic (no Lyapunov function)",
}


def _describe(var: Var) -> Var:
    prefix, _, axis = var.name.partition(".")
    text = _DESCRIPTIONS.get(prefix)
    if text is None:
        return var
    return Var(var.name, var.kind, var.causality, text.format(axis=axis), var.unit, var.start)


class ModelBasedPidController(SuiteSlave):
    """Feedback linearisation (M̂ and q̂ + ĉ cancelled) and a PID on the pose error in {B}."""

    description = (
        "Model-based PID dynamic-positioning controller for Vereniki (feedback linearisation, "
        "PID with anti-windup), the comparison of the paper's Table II; optional EKF observer"
    )
    parameter_set = pid.PidParams

    @classmethod
    def interface(cls) -> list[Var]:
        """The backstepping controller's inputs and outputs, with this law's descriptions."""
        return [_describe(v) for v in BacksteppingController.interface()]

    def _inputs(self) -> bs.ControllerInputs:
        return bs.ControllerInputs(
            pose_meas=np.array(self.read(POSE_MEAS), dtype=float),
            velocity_meas=np.array(self.read(VELOCITY_MEAS), dtype=float),
            tau_c=np.array(self.read(TAU_C), dtype=float),
            reference_pose=np.array(self.read(REF_POSE), dtype=float),
            reference_velocity=np.array(self.read(REF_VELOCITY), dtype=float),
            gnss_ok=bool(self.values["gnss_ok"]),
        )

    def setup(self, start_time: float) -> None:
        self._model = pid.PidModel.from_params(self.parameters(pid.PidParams))
        self._state = pid.controller_init()
        # Outputs at initialization from the start inputs; the integral and the observer start
        # at the first step (a start value is no measurement).
        _, out = pid.control_step(self._model, self._state, self._inputs(), 0.0)
        self._publish(out)

    def advance(self, current_time: float, step_size: float) -> None:
        self._state, out = pid.control_step(self._model, self._state, self._inputs(), step_size)
        self._publish(out)

    def _publish(self, out: bs.ControllerOutputs) -> None:
        self.publish({"lyapunov": float(out.lyapunov)})
        self.publish_vectors(
            ("tau_cmd", _LOAD, out.tau_cmd),
            ("error", _POSE, out.error),
            ("estimate", _ESTIMATE, out.estimate),
        )
