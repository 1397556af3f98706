"""``ModelBasedPidController``: the model-based PID the paper compares with (Table II) as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.pid`. Its inputs and outputs are the
backstepping controller's, name for name (``shared/spec/interfaces.md``), so a system swaps one
for the other by the FMU's ``source`` alone; its model parameters are the backstepping
controller's too. Interface table: ``fmus/controller/ModelBasedPidController.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..fmi.slave import Var
from ..numerics import pid
from .backstepping_controller import BacksteppingController

__all__ = ["ModelBasedPidController"]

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


class ModelBasedPidController(BacksteppingController):
    """Feedback linearisation (M̂ and q̂ + ĉ cancelled) and a PID on the pose error in {B}.

    The backstepping wrapper with another law: same inputs, outputs and publishing.
    """

    description = (
        "Model-based PID dynamic-positioning controller for Vereniki (feedback linearisation, "
        "PID with anti-windup), the comparison of the paper's Table II; optional EKF observer"
    )
    parameter_set = pid.PidParams

    @classmethod
    def interface(cls) -> list[Var]:
        """The backstepping controller's inputs and outputs, with this law's descriptions."""
        return [_describe(v) for v in BacksteppingController.interface()]

    def _law(self) -> tuple[Callable[[Any], Any], Callable[[], Any], Callable[..., Any]]:
        return pid.PidModel.from_params, pid.controller_init, pid.control_step
