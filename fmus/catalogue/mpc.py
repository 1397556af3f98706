"""Catalogue entry of ModelBasedMpcController.fmu: the controller interface and its additions.

Its OSP groups are the controller interface's, group for group (a system file's group
connections hold when it replaces another controller), plus its own ``jet_status`` and ``mpc``.
"""

from __future__ import annotations

from ..interfaces import CONTROLLER, MPC
from ..numerics.model_based_mpc import MpcControllerParams
from .common import FmuSpec, catalogue_entry

__all__ = ["mpc"]

REQUIREMENTS = ("osqp>=1.0", "scipy")
"""What the host's Python needs beyond numpy (resources/requirements.txt)."""


def mpc() -> FmuSpec:
    """The model-based MPC controller, with the controller interface."""
    return catalogue_entry(
        "ModelBasedMpcController", "controller", "model_based_mpc_controller", CONTROLLER + MPC,
        MpcControllerParams, doc="ModelBasedMpcController.md", requirements=REQUIREMENTS,
    )  # fmt: skip
