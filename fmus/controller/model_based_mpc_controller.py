"""``ModelBasedMpcController``: the model-based linear MPC of the paper's Table II as an FMU.

A thin pythonfmu wrapper over :mod:`fmus.numerics.model_based_mpc`: the controller interface
(:class:`~fmus.controller.base.ControllerSlave`), so a system swaps it for the backstepping
controller by the FMU's ``source`` alone, plus the jets it may plan with (``jet_ok.*``, inputs
a system may leave unconnected) and the QP solver's record (``mpc.*``). The one FMU of the suite
whose host needs more than numpy: OSQP (``osqp``, with its ``scipy``), listed in its resources'
``requirements.txt``; a host without it gets one error at instantiation naming the package.
Interface table: ``fmus/controller/ModelBasedMpcController.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pythonfmu.enums import Fmi2Status

from ..interfaces import CONTROLLER, MPC
from ..interfaces import MpcSignals as S
from ..numerics import model_based_mpc as mpc
from ..numerics.dp_control import ControllerOutputs
from ..numerics.mpc import require_solver
from .base import ControllerSlave, Law

__all__ = ["ModelBasedMpcController"]


class ModelBasedMpcController(ControllerSlave):
    """Feedback linearisation and a linear MPC with the jets' capacity as constraints."""

    description = (
        "Model-based linear MPC dynamic-positioning controller for Vereniki (feedback "
        "linearisation, OSQP, the jets' capacity as constraints), the comparison of the paper's "
        "Table II; optional EKF observer"
    )
    initial_dependencies = mpc.INITIAL_DEPENDENCIES
    parameter_set = mpc.MpcControllerParams
    interface = (
        CONTROLLER.described(
            {
                "tau_cmd": "commanded load M_hat (R^T a, a_psi) - h of the MPC's first move, held "
                "between solves, to the allocator: {axis}",
                "lyapunov": "the MPC's cost-to-go s^T P s of the state at the last solve, a "
                "diagnostic (no Lyapunov function)",
            }
        )
        + MPC
    )

    def __init__(self, **kwargs: Any) -> None:
        require_solver()  # a host without osqp: one clear error now, not at the first step
        super().__init__(**kwargs)

    @classmethod
    def law(cls) -> Law:
        return mpc.MpcModel.from_params, mpc.controller_init, mpc.control_step

    def setup(self, start_time: float) -> None:
        self._publish_solver = self.publisher(S.solver, kind=int)
        self._publish_time = self.publisher(S.solve_time)
        super().setup(start_time)

    def _inputs(self) -> mpc.MpcInputs:
        base = super()._inputs()
        jet_ok = tuple(bool(ok) for ok in self.read(S.jet_ok))
        return mpc.MpcInputs(**base.__dict__, jet_ok=jet_ok)  # type: ignore[arg-type]

    def publish_outputs(self, out: ControllerOutputs) -> None:
        super().publish_outputs(out)
        assert isinstance(out, mpc.MpcOutputs)
        self._publish_solver((out.status, out.iterations, out.failures))
        self._publish_time(np.array([out.solve_time]))
        if out.warning is not None:
            self.log(f"{self.instance_name}: {out.warning}", Fmi2Status.warning)
