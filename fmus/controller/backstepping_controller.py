"""``BacksteppingController``: the paper's backstepping DP controller (case A and B) as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.backstepping`: the controller interface
(:class:`~fmus.controller.base.ControllerSlave`), its parameters
:class:`~fmus.numerics.backstepping.ControllerParams` read at initialization, one controller
sample per step. Interface table: ``fmus/controller/README.md``.
"""

from __future__ import annotations

from ..numerics import backstepping as bs
from .base import ControllerSlave, Law

__all__ = ["BacksteppingController"]


class BacksteppingController(ControllerSlave):
    """Backstepping DP controller of Tsopelakos et al., case A (7a) or B (7b), optional EKF."""

    description = (
        "Backstepping dynamic-positioning controller for Vereniki (case A: first-order, "
        "case B: second-order force dynamics), with an optional EKF observer"
    )
    initial_dependencies = bs.INITIAL_DEPENDENCIES
    parameter_set = bs.ControllerParams

    @classmethod
    def law(cls) -> Law:
        return bs.ControllerModel.from_params, bs.controller_init, bs.control_step
