"""Catalogue entry of ModelBasedPidController.fmu: the controller interface and its OSP groups.

Its contract is the backstepping controller's (interfaces.md) less the backstepping-only
parameters (``variant``, ``gains_*``, ``derivative_filter_time``), plus its own gains; its OSP
groups are the backstepping controller's, group for group, so a system file's group
connections hold when one controller replaces the other.
"""

from __future__ import annotations

from .common import Contract, FmuSpec
from .controller import controller

__all__ = ["pid"]

_BACKSTEPPING_ONLY = ("variant", "gains_a.", "gains_b.", "derivative_filter_time")


def pid() -> FmuSpec:
    """The model-based PID controller, with the backstepping controller's interface."""
    backstepping = controller()
    contract = [c for c in backstepping.contract if not c.name.startswith(_BACKSTEPPING_ONLY)]
    for axis in ("surge", "sway", "yaw"):
        contract += [
            Contract(f"{axis}.omega", "parameter", "Real", "rad/s"),
            Contract(f"{axis}.zeta", "parameter", "Real"),
            Contract(f"{axis}.integral_time", "parameter", "Real", "s"),
        ]
    contract += [
        Contract("force_max", "parameter", "Real", "N"),
        Contract("torque_max", "parameter", "Real", "N.m"),
        Contract("integral_force_max", "parameter", "Real", "N"),
        Contract("integral_torque_max", "parameter", "Real", "N.m"),
    ]
    contract += [Contract(name, "parameter", "Real", "m") for name in ("d_AG", "d_DG", "d_DC")]
    contract.append(Contract("coriolis", "parameter", "Boolean"))
    return FmuSpec(
        "ModelBasedPidController",
        "controller",
        "model_based_pid_controller",
        tuple(contract),
        backstepping.osp_groups,
        contract_prefixes=backstepping.contract_prefixes,
        doc="ModelBasedPidController.md",
    )
