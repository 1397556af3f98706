"""``VerenikiPlant``: the platform, its three jets and its sea, as an FMI 2.0 co-simulation slave.

A thin pythonfmu wrapper: it declares the interface of ``shared/spec/interfaces.md``, reads the
parameters into :class:`~fmus.numerics.plant.PlantParams` at initialization, and at each step
calls :func:`fmus.numerics.plant.step` and publishes :func:`fmus.numerics.plant.outputs`.
Interface table: ``fmus/plant/README.md``.
"""

from __future__ import annotations

import numpy as np

from ..fmi.slave import SuiteSlave, Var, vector_vars
from ..numerics import plant
from ..numerics.parameters import JETS

__all__ = ["VerenikiPlant"]

_POSE, _VEL, _LOAD = ("x", "y", "psi"), ("u", "v", "r"), ("Fx", "Fy", "Nz")
_POSE_UNITS, _VEL_UNITS, _LOAD_UNITS = ("m", "m", "rad"), ("m/s", "m/s", "rad/s"), ("N", "N", "N.m")
_ENERGY = ("thrust_squared", "thrust_impulse", "propulsion")
_SEA = (
    "wind_speed", "wind_direction", "current_speed", "current_direction", "drift_force",
    "wave_direction",
)  # fmt: skip
_SEA_UNITS = ("m/s", "rad", "m/s", "rad", "N", "rad")

THRUST_CMD = tuple(f"jet_thrust_cmd.{j}" for j in JETS)
ANGLE_CMD = tuple(f"jet_angle_cmd.{j}" for j in JETS)


class VerenikiPlant(SuiteSlave):
    """Vereniki: 3-DOF platform with three rotating pump-jets, wind, current, waves, sensors."""

    description = (
        "Triangular DP platform Vereniki: 3-DOF dynamics, three rotating pump-jets "
        "with thrust and rate limits, wind, current, waves and sensor noise"
    )
    parameter_set = plant.PlantParams

    @classmethod
    def interface(cls) -> list[Var]:
        return (
            vector_vars(
                "jet_thrust_cmd",
                JETS,
                "input",
                "commanded thrust of jet {axis} (saturated to [0, thrust_max])",
                "N",
            )
            + vector_vars(
                "jet_angle_cmd",
                JETS,
                "input",
                "commanded angle of jet {axis} (it turns the short way)",
                "rad",
            )
            + vector_vars("pose", _POSE, "output", "true pose of G in {{I}}: {axis}", _POSE_UNITS)
            + vector_vars(
                "velocity", _VEL, "output", "true body velocity in {{B}}: {axis}", _VEL_UNITS
            )
            + vector_vars(
                "pose_meas",
                _POSE,
                "output",
                "measured pose (GNSS, compass; noisy): {axis}",
                _POSE_UNITS,
            )
            + vector_vars(
                "velocity_meas",
                _VEL,
                "output",
                "measured body velocity (Doppler, gyro): {axis}",
                _VEL_UNITS,
            )
            + [
                Var(
                    "gnss_ok",
                    bool,
                    "output",
                    "GNSS position valid (false during a dropout)",
                    start=True,
                )
            ]
            + vector_vars("jet_thrust", JETS, "output", "actual thrust of jet {axis}", "N")
            + vector_vars(
                "jet_angle", JETS, "output", "actual angle of jet {axis}, in (-pi, pi]", "rad"
            )
            + vector_vars(
                "jet_ok",
                JETS,
                "output",
                "jet {axis} available (false after its failure)",
                kind=bool,
            )
            + vector_vars(
                "tau_c",
                _LOAD,
                "output",
                "actual control load of the jets on G, {{B}}: {axis}",
                _LOAD_UNITS,
            )
            + vector_vars(
                "tau_env",
                _LOAD,
                "output",
                "wind + wave-drift load on G, {{B}}: {axis}",
                _LOAD_UNITS,
            )
            + [
                Var(
                    "energy.thrust_squared",
                    float,
                    "output",
                    "integral of sum J_i^2 dt (Table I)",
                    "N2.s",
                ),
                Var("energy.thrust_impulse", float, "output", "integral of sum J_i dt", "N.s"),
                Var(
                    "energy.propulsion",
                    float,
                    "output",
                    "ideal jet energy, integral of sum J_i^1.5 / sqrt(2 rho A_n) dt",
                    "J",
                ),
            ]
            + vector_vars(
                "sea",
                _SEA,
                "output",
                "the sea at G: {axis} (mean + gust wind; directions toward, in {{I}})",
                _SEA_UNITS,
            )
        )

    def setup(self, start_time: float) -> None:
        self._publish_real = self.publisher(
            ("pose", _POSE),
            ("velocity", _VEL),
            ("pose_meas", _POSE),
            ("velocity_meas", _VEL),
            ("jet_thrust", JETS),
            ("jet_angle", JETS),
            ("tau_c", _LOAD),
            ("tau_env", _LOAD),
            ("energy", _ENERGY),
            ("sea", _SEA),
        )
        self._publish_bool = self.publisher("gnss_ok", ("jet_ok", JETS), kind=bool)
        params = self.parameters(plant.PlantParams)
        self._model = plant.PlantModel.from_params(params)
        self._rng = np.random.default_rng(params.seed)
        self._state = plant.initial_state(self._model, start_time, self._rng)
        self._publish()

    def advance(self, current_time: float, step_size: float) -> None:
        thrust = np.array(self.read(THRUST_CMD), dtype=float)
        angle = np.array(self.read(ANGLE_CMD), dtype=float)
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
