"""Catalogue entry of ModelBasedPidController.fmu: the controller interface, its own gains.

Its OSP groups are the controller interface's, group for group, so a system file's group
connections hold when one controller replaces the other.
"""

from __future__ import annotations

from ..interfaces import CONTROLLER
from ..numerics.pid import PidParams
from .common import FmuSpec, catalogue_entry

__all__ = ["pid"]


def pid() -> FmuSpec:
    """The model-based PID controller, with the controller interface."""
    return catalogue_entry(
        "ModelBasedPidController", "controller", "model_based_pid_controller", CONTROLLER,
        PidParams, doc="ModelBasedPidController.md",
    )  # fmt: skip
