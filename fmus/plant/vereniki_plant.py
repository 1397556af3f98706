"""``VerenikiPlant``: the platform, its three jets and its sea, as an FMI 2.0 co-simulation slave.

A thin pythonfmu wrapper: its interface is :data:`fmus.interfaces.PLANT`; it reads the
parameters into :class:`~fmus.numerics.plant.PlantParams` at initialization, and at each step
calls :func:`fmus.numerics.plant.step` and publishes :func:`fmus.numerics.plant.outputs`.
Interface table: ``fmus/plant/README.md``.
"""

from __future__ import annotations

import numpy as np

from ..fmi.slave import SuiteSlave
from ..interfaces import PLANT
from ..interfaces import PlantSignals as S
from ..numerics import plant

__all__ = ["VerenikiPlant"]


class VerenikiPlant(SuiteSlave):
    """Vereniki: 3-DOF platform with three rotating pump-jets, wind, current, waves, sensors."""

    description = (
        "Triangular DP platform Vereniki: 3-DOF dynamics, three rotating pump-jets "
        "with thrust and rate limits, wind, current, waves and sensor noise"
    )
    initial_dependencies = plant.INITIAL_DEPENDENCIES
    parameter_set = plant.PlantParams
    interface = PLANT

    def setup(self, start_time: float) -> None:
        self._publish_real = self.publisher(
            S.pose,
            S.velocity,
            S.pose_meas,
            S.velocity_meas,
            S.jet_thrust,
            S.jet_angle,
            S.tau_c,
            S.tau_env,
            S.energy,
            S.sea,
        )
        self._publish_bool = self.publisher(S.gnss_ok, S.jet_ok, kind=bool)
        params = self.parameters(plant.PlantParams)
        self._model = plant.PlantModel.from_params(params)
        self._rng = np.random.default_rng(params.seed)
        self._state = plant.initial_state(self._model, start_time, self._rng)
        self._publish()

    def advance(self, current_time: float, step_size: float) -> None:
        thrust = np.array(self.read(S.jet_thrust_cmd), dtype=float)
        angle = np.array(self.read(S.jet_angle_cmd), dtype=float)
        self._state = plant.step(
            self._model, self._state, thrust, angle, current_time + step_size, self._rng
        )
        self._publish()

    def _publish(self) -> None:
        out = plant.outputs(self._model, self._state)
        self._publish_real(
            out.pose,
            out.velocity,
            out.pose_meas,
            out.velocity_meas,
            out.jet_thrust,
            out.jet_angle,
            out.tau_c,
            out.tau_env,
            out.energy,
            out.sea,
        )
        self._publish_bool(out.gnss_ok, out.jet_ok)
