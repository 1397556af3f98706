"""Catalogue entry of BacksteppingController.fmu: from the controller interface and its
parameters."""

from __future__ import annotations

from ..interfaces import CONTROLLER
from ..numerics.backstepping import ControllerParams
from .common import FmuSpec, catalogue_entry

__all__ = ["controller"]


def controller() -> FmuSpec:
    """The backstepping controller, case A and B, with its optional observer."""
    return catalogue_entry(
        "BacksteppingController", "controller", "backstepping_controller", CONTROLLER,
        ControllerParams,
    )  # fmt: skip
