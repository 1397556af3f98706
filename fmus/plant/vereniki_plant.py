"""``VerenikiPlant``: the platform, its three jets and its sea, as an FMI 2.0 co-simulation slave.

A thin pythonfmu wrapper: it declares the interface of ``shared/spec/interfaces.md``, reads the
parameters into :class:`~fmus.numerics.plant.PlantParams` at initialization, and at each step
calls :func:`fmus.numerics.plant.step` and publishes :func:`fmus.numerics.plant.outputs`.
Interface table: ``fmus/plant/README.md``.
"""

from __future__ import annotations

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

from ..fmi.slave import SuiteSlave, Var
from ..numerics import plant
from ..numerics.parameters import JETS

__all__ = ["VerenikiPlant"]

_POSE, _VEL, _LOAD = ("x", "y", "psi"), ("u", "v", "r"), ("Fx", "Fy", "Nz")
_POSE_UNITS, _VEL_UNITS, _LOAD_UNITS = ("m", "m", "rad"), ("m/s", "m/s", "rad/s"), ("N", "N", "N.m")

THRUST_CMD = tuple(f"jet_thrust_cmd.{j}" for j in JETS)
ANGLE_CMD = tuple(f"jet_angle_cmd.{j}" for j in JETS)


def _vector(prefix: str, axes: tuple[str, ...], units: tuple[str, ...], what: str) -> list[Var]:
    return [
        Var(f"{prefix}.{a}", float, "output", f"{what}: {a}", u)
        for a, u in zip(axes, units, strict=True)
    ]


def _flag(name: str, doc: str) -> Var:
    return Var(name, bool, "output", doc, start=True)


def _interface() -> list[Var]:
    inputs = [
        Var(n, float, "input", f"commanded thrust of jet {j} (saturated to [0, thrust_max])", "N")
        for n, j in zip(THRUST_CMD, JETS, strict=True)
    ]
    inputs += [
        Var(n, float, "input", f"commanded angle of jet {j} (it turns the short way)", "rad")
        for n, j in zip(ANGLE_CMD, JETS, strict=True)
    ]
    outputs = (
        _vector("pose", _POSE, _POSE_UNITS, "true pose of G in {I}")
        + _vector("velocity", _VEL, _VEL_UNITS, "true body velocity in {B}")
        + _vector("pose_meas", _POSE, _POSE_UNITS, "measured pose (GNSS, compass; noisy)")
        + _vector("velocity_meas", _VEL, _VEL_UNITS, "measured body velocity (Doppler, gyro)")
        + [_flag("gnss_ok", "GNSS position valid (false during a dropout)")]
        + [Var(f"jet_thrust.{j}", float, "output", f"actual thrust of jet {j}", "N") for j in JETS]
        + [
            Var(f"jet_angle.{j}", float, "output", f"actual angle of jet {j}, in (-pi, pi]", "rad")
            for j in JETS
        ]
        + [_flag(f"jet_ok.{j}", f"jet {j} available (false after its failure)") for j in JETS]
        + _vector("tau_c", _LOAD, _LOAD_UNITS, "actual control load of the jets on G, {B}")
        + _vector("tau_env", _LOAD, _LOAD_UNITS, "wind + wave-drift load on G, {B}")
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
    )
    return inputs + outputs


class VerenikiPlant(SuiteSlave):
    """Vereniki: 3-DOF platform with three rotating pump-jets, wind, current, waves, sensors."""

    description = (
        "Triangular DP platform Vereniki: 3-DOF dynamics, three rotating pump-jets "
        "with thrust and rate limits, wind, current, waves and sensor noise"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=107.0, step_size=0.05)

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.add_parameters(plant.PlantParams)
        for var in _interface():
            self.add_variable(var)

    def setup(self, start_time: float) -> None:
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
        values: dict[str, object] = {"gnss_ok": bool(out.gnss_ok)}
        for prefix, axes, vec in (
            ("pose", _POSE, out.pose),
            ("velocity", _VEL, out.velocity),
            ("pose_meas", _POSE, out.pose_meas),
            ("velocity_meas", _VEL, out.velocity_meas),
            ("jet_thrust", JETS, out.jet_thrust),
            ("jet_angle", JETS, out.jet_angle),
            ("tau_c", _LOAD, out.tau_c),
            ("tau_env", _LOAD, out.tau_env),
            ("energy", ("thrust_squared", "thrust_impulse", "propulsion"), out.energy),
        ):
            values.update({f"{prefix}.{a}": float(v) for a, v in zip(axes, vec, strict=True)})
        values.update({f"jet_ok.{j}": bool(ok) for j, ok in zip(JETS, out.jet_ok, strict=True)})
        self.publish(values)
