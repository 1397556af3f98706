"""The whole system as a plain Python loop over the numerics, with no FMI at all.

The same plant, controller and allocator the FMUs wrap, connected as the suite's default system
(``docs/interfaces.md``) and stepped in Gauss–Seidel order plant → controller →
allocator: at every macro step the plant advances under the commands of the previous step,
then the controller and the allocator sample its new outputs, so a command reaches the plant in
the next plant step. It is the reference the co-simulation is compared against, and the floor
of what a co-simulation of these models can cost.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import allocation, backstepping, plant
from .parameters import ParamSet, from_flat, specs

__all__ = ["LoopResult", "simulate", "simulate_values"]


@dataclass(frozen=True)
class LoopResult:
    """Recorded signals, one row per macro step including t0 (shapes (n + 1, k))."""

    t: NDArray[np.float64]
    pose: NDArray[np.float64]  # true (x, y, ψ)
    velocity: NDArray[np.float64]  # true (u, v, r)
    pose_meas: NDArray[np.float64]
    gnss_ok: NDArray[np.bool_]
    estimate: NDArray[np.float64]  # the controller's (x, y, ψ, u, v, r, b_x, b_y, b_n)
    tau_cmd: NDArray[np.float64]
    thrust_cmd: NDArray[np.float64]  # allocator → plant
    thrust: NDArray[np.float64]  # actual jet thrusts
    tul_p: NDArray[np.float64]
    energy: NDArray[np.float64]  # thrust_squared [N²·s], thrust_impulse [N·s], propulsion [J]


def simulate(
    plant_params: plant.PlantParams,
    controller_params: backstepping.ControllerParams,
    allocator_params: allocation.AllocatorParams,
    duration: float,
    step: float = 0.05,
    reference: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> LoopResult:
    """Run the default system for ``duration`` seconds at macro step ``step``."""
    n = round(duration / step)
    p_model = plant.PlantModel.from_params(plant_params)
    c_model = backstepping.ControllerModel.from_params(controller_params)
    a_model = allocation.AllocatorModel.from_params(allocator_params)
    rng = np.random.default_rng(plant_params.seed)
    p_state = plant.initial_state(p_model, 0.0, rng)
    c_state = backstepping.controller_init()
    out = plant.outputs(p_model, p_state)
    ref_pose, ref_vel = np.array(reference, dtype=float), np.zeros(3)
    # Initialization as a co-simulation master does it, passing the initial outputs around the
    # loop: the controller's first sample (dt = 0, its state left at the start) and the
    # allocation (d_init not latched) from the plant's initial outputs give the first commands.
    c_in = backstepping.ControllerInputs(
        out.pose_meas, out.velocity_meas, out.tau_c, ref_pose, ref_vel, out.gnss_ok
    )
    _, c_out = backstepping.control_step(c_model, c_state, c_in, 0.0)
    a_in = allocation.AllocatorInputs.of(
        c_out.tau_cmd, out.pose_meas[:2], ref_pose[:2], out.jet_ok, out.jet_angle
    )
    a_state = allocation.initial_state(a_model, out.jet_angle)
    a_state, a_out = allocation.step(a_model, a_state, a_in, latch=False)
    thrust_cmd, angle_cmd = a_out.thrust_cmd, a_out.angle_cmd

    rec = {
        name: np.zeros((n + 1, k))
        for name, k in (
            ("pose", 3),
            ("velocity", 3),
            ("pose_meas", 3),
            ("estimate", 9),
            ("tau_cmd", 3),
            ("thrust_cmd", 3),
            ("thrust", 3),
            ("tul_p", 1),
            ("energy", 3),
        )
    }
    gnss = np.zeros(n + 1, dtype=bool)

    def record(
        k: int,
        o: plant.PlantOutputs,
        est: NDArray[np.float64],
        tau: NDArray[np.float64],
        tul_p: float,
    ) -> None:
        for name, value in (
            ("pose", o.pose),
            ("velocity", o.velocity),
            ("pose_meas", o.pose_meas),
            ("estimate", est),
            ("tau_cmd", tau),
            ("thrust_cmd", thrust_cmd),
            ("thrust", o.jet_thrust),
            ("tul_p", tul_p),
            ("energy", o.energy),
        ):
            rec[name][k] = value
        gnss[k] = o.gnss_ok

    record(0, out, c_out.estimate, c_out.tau_cmd, a_out.p)
    for k in range(n):
        p_state = plant.step(p_model, p_state, thrust_cmd, angle_cmd, k * step + step, rng)
        out = plant.outputs(p_model, p_state)
        c_in = backstepping.ControllerInputs(
            out.pose_meas, out.velocity_meas, out.tau_c, ref_pose, ref_vel, out.gnss_ok
        )
        c_state, c_out = backstepping.control_step(c_model, c_state, c_in, step)
        a_in = allocation.AllocatorInputs.of(
            c_out.tau_cmd, out.pose_meas[:2], ref_pose[:2], out.jet_ok, out.jet_angle
        )
        a_state, a_out = allocation.step(a_model, a_state, a_in)
        thrust_cmd, angle_cmd = a_out.thrust_cmd, a_out.angle_cmd
        record(k + 1, out, c_out.estimate, c_out.tau_cmd, a_out.p)
    columns = {name: (value[:, 0] if name == "tul_p" else value) for name, value in rec.items()}
    times = np.arange(n + 1, dtype=np.float64) * step
    return LoopResult(t=times, gnss_ok=gnss, **columns)


def simulate_values(
    values: Mapping[str, Mapping[str, Any]],
    duration: float,
    step: float = 0.05,
    reference: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> LoopResult:
    """:func:`simulate` from the values an FMU host would set, per instance (``plant``,
    ``controller``, ``allocator``: ``{"mass": …, "gains_a.k": …}``); names that are not
    parameters of that instance (inputs such as ``reference.x``) are left out."""

    def params(cls: type[ParamSet], instance: str) -> Any:
        names = {spec.name for spec in specs(cls)}
        given = values.get(instance, {})
        return from_flat(cls, {k: v for k, v in given.items() if k in names})

    return simulate(
        params(plant.PlantParams, "plant"),
        params(backstepping.ControllerParams, "controller"),
        params(allocation.AllocatorParams, "allocator"),
        duration,
        step,
        reference,
    )
