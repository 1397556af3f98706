"""The controller in the whole system (plant + controller + allocator numerics, no FMI).

The spec's saturation fact for the paper's gains, and the observer on the station-keeping
conditions of ``scenarios.md`` (600 s from the paper's start, default sea, ±1 m / ±1° noise).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.numerics import allocation, backstepping, closed_loop, plant
from fmus.numerics.parameters import from_flat

from .test_backstepping import TUNED

pytestmark = pytest.mark.slow


def _run(plant_flat: dict, controller_flat: dict, allocator_flat: dict, duration: float):  # type: ignore[no-untyped-def]
    return closed_loop.simulate(
        from_flat(plant.PlantParams, plant_flat),
        from_flat(backstepping.ControllerParams, controller_flat),
        from_flat(allocation.AllocatorParams, allocator_flat),
        duration,
    )


@pytest.mark.parametrize("variant", [1, 2])
def test_paper_gains_saturate_the_jets_almost_all_the_time(variant: int) -> None:
    """control.md: the position stiffness of the paper's gains (0.77 MN/m in case A, 2.3 MN/m in
    case B) against 60 kN of thrust keeps the commands at the limit, whatever the case."""
    run = _run({}, {"variant": variant}, {}, 107.0)
    at_limit = np.max(run.thrust_cmd, axis=1) >= plant.PlantParams().thrust_max - 1e-6
    assert at_limit[1:].mean() > 0.95  # measured: 0.999 (case A), 1.000 (case B)
    # Hence the energy does not depend on the case: within 5 % of the all-saturated 1200 kN²·s/s.
    energy = run.energy[-1, 0] / 1e6  # [kN²·s]
    assert energy == pytest.approx(1200.0 * 107.0, rel=0.05)


@pytest.fixture(scope="module")
def station_keeping() -> dict[str, closed_loop.LoopResult]:
    controller = {**TUNED, "observer": 1, "bias_feedforward": True}
    allocator = {"tul.enabled": True}
    return {
        "plain": _run({}, controller, allocator, 600.0),
        "dropout": _run(
            {"gnss_dropout.start": 300.0, "gnss_dropout.duration": 30.0},
            controller,
            allocator,
            600.0,
        ),
    }


def _errors(run: closed_loop.LoopResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    position = np.hypot(*(run.estimate[:, :2] - run.pose[:, :2]).T)
    speed = np.hypot(*(run.estimate[:, 3:5] - run.velocity[:, :2]).T)
    wrapped = np.remainder(run.estimate[:, 2] - run.pose[:, 2] + math.pi, 2 * math.pi)
    heading = np.abs(wrapped - math.pi)
    return position, speed, heading


def test_observer_accuracy_on_station_keeping(station_keeping: dict) -> None:
    run = station_keeping["plain"]
    position, speed, heading = _errors(run)
    settled = run.t >= 10.0  # the first 10 s: the filter converges from the first fix
    rms = lambda e: float(np.sqrt(np.mean(e[settled] ** 2)))  # noqa: E731
    # Measured: 0.066 m, 0.012 m/s, 0.076°; the raw GNSS error is 0.82 m RMS.
    assert rms(position) <= 0.3
    assert rms(speed) <= 0.03
    assert math.degrees(rms(heading)) <= 0.5
    raw = np.hypot(*(run.pose_meas[:, :2] - run.pose[:, :2]).T)
    assert rms(position) < 0.25 * rms(raw)
    assert np.all(np.isfinite(run.estimate))
    assert np.all((-math.pi < run.estimate[:, 2]) & (run.estimate[:, 2] <= math.pi))


def test_observer_predicts_through_a_gnss_dropout(station_keeping: dict) -> None:
    run = station_keeping["dropout"]
    gap = (run.t >= 300.0) & (run.t < 330.0)
    assert not run.gnss_ok[gap].any()
    assert run.gnss_ok[~gap].all()
    held = run.pose_meas[gap, :2]
    assert np.all(held == held[0])  # the plant holds the last fix: nothing new to fuse
    position, _, _ = _errors(run)
    at_start = position[np.argmax(gap)]
    assert position[gap].max() - at_start < 2.0  # measured: ≈ 0.14 m at worst in the gap
    distance = np.hypot(run.pose[:, 0], run.pose[:, 1])
    assert distance[gap].max() < 5.0  # and the platform stays in the circle through it
