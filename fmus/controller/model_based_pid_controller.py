"""``ModelBasedPidController``: the model-based PID the paper compares with (Table II) as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.pid`. Its inputs and outputs are the
controller interface (:class:`~fmus.controller.base.ControllerSlave`), name for name, so a
system swaps it for the backstepping controller by the FMU's ``source`` alone; its model
parameters are the backstepping controller's too. Interface table:
``fmus/controller/ModelBasedPidController.md``.
"""

from __future__ import annotations

from ..interfaces import CONTROLLER
from ..numerics import pid
from .base import ControllerSlave, Law

__all__ = ["ModelBasedPidController"]


class ModelBasedPidController(ControllerSlave):
    """Feedback linearisation (M̂ and q̂ + ĉ cancelled) and a PID on the pose error in {B}."""

    description = (
        "Model-based PID dynamic-positioning controller for Vereniki (feedback linearisation, "
        "PID with anti-windup), the comparison of the paper's Table II; optional EKF observer"
    )
    initial_dependencies = pid.INITIAL_DEPENDENCIES
    parameter_set = pid.PidParams
    # The controller interface in this law's words (never another name or unit).
    interface = CONTROLLER.described(
        {
            "tau_c": "actual control load on G, {{B}} (used by the observer only): {axis}",
            "tau_cmd": (
                "commanded load -(q_hat + c_hat) + M_hat a_des, saturated, to the allocator: {axis}"
            ),
            "lyapunov": (
                "quadratic error energy of the PD part [J], a diagnostic (no Lyapunov function)"
            ),
        }
    )

    @classmethod
    def law(cls) -> Law:
        return pid.PidModel.from_params, pid.controller_init, pid.control_step
