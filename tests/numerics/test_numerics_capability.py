"""The sea set by one number (the plant's ``sea_state``) and the static DP capability: hand-computed
limits, the utilisation against an independent solver, and the properties a capability has (a
failure never raises a limit; the limit is continuous in direction)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from fmus.numerics import capability as cap
from fmus.numerics.environment import wmo_wave_height
from fmus.numerics.geometry import control_matrix
from fmus.numerics.parameters import from_flat
from fmus.numerics.plant import (
    PlantModel,
    PlantParams,
    apply_sea_state,
    initial_state,
    mean_environment_load,
    outputs,
)

P = PlantParams()
B = control_matrix(P.d_AG, P.d_DG, P.d_DC)
ALL = np.ones(3, dtype=bool)


# ------------------------------------------------------------------ the sea as one number


@pytest.mark.parametrize(
    ("speed", "height"), [(0.0, 0.0), (7.9, 1.0), (9.3, 1.5), (13.8, 3.0), (24.4, 7.0)]
)
def test_wmo_wave_height_interpolates_the_beaufort_table(speed: float, height: float) -> None:
    assert wmo_wave_height(speed) == pytest.approx(height, abs=1e-12)


def test_wmo_wave_height_refuses_speeds_off_the_table() -> None:
    with pytest.raises(ValueError, match=r"outside 0 … 24.4 m/s"):
        wmo_wave_height(30.0)


def test_the_sea_state_sets_wind_waves_and_current_from_one_direction() -> None:
    given = P.replace(
        **{"sea_state.enabled": True, "sea_state.wind_speed": 9.3, "sea_state.from_direction": 0.5}
    )
    sea = apply_sea_state(given)
    toward = 0.5 + math.pi
    assert sea.wind.speed == 9.3
    assert sea.wind.direction == sea.current.direction == sea.waves.direction == toward
    assert sea.waves.drift_mean == pytest.approx(P.waves.drift_mean * 1.5**2)  # H = 1.5 m
    assert sea.waves.drift_std == pytest.approx(P.waves.drift_std * 1.5**2)
    assert sea.waves.drift_max == pytest.approx(P.waves.drift_max * 1.5**2)
    assert sea.current.speed == P.current.speed  # the site's current
    assert apply_sea_state(sea) == sea  # applied once: off in the result
    assert apply_sea_state(P) is P  # off by default: every load as given


def test_a_bad_sea_state_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match=r"sea_state.wind_speed = 30.0"):
        from_flat(PlantParams, {"sea_state.wind_speed": 30.0})


def test_the_plant_runs_the_sea_the_state_sets() -> None:
    """At t0 (gusts off, the drift at its mean) the plant's tau_env is the mean load's wind and
    drift: the static analysis and the time domain see one sea."""
    flat = {
        "sea_state.enabled": True,
        "sea_state.wind_speed": 12.0,
        "sea_state.from_direction": 2.0,
        "wind.gusts": False,
        "current.speed": 0.0,  # tau_env holds wind and drift only: no current drag
        "initial.u": 0.0,
        "initial.v": 0.0,
        "initial.r": 0.0,
        "initial.psi": 0.0,
    }
    model = PlantModel.from_params(from_flat(PlantParams, flat))
    state = initial_state(model, 0.0, np.random.default_rng(1))
    np.testing.assert_allclose(
        outputs(model, state).tau_env, mean_environment_load(model), rtol=1e-12, atol=1e-9
    )


# ------------------------------------------------------------------ the utilisation


def test_a_pure_surge_load_is_shared_by_the_three_jets() -> None:
    u, f = cap.utilisation(B, np.array([30_000.0, 0.0, 0.0]), ALL, 20_000.0)
    assert u == pytest.approx(0.5, rel=1e-9)
    np.testing.assert_allclose(f, [10_000.0, 0.0] * 3, atol=1e-3)


SIDES = 720  # the LP's polygon: within cos(π/720) = 1 − 9.5e-6 of the circle


def _reference(tau: np.ndarray, available: np.ndarray) -> float:
    """An independent bound: the LP min t s.t. B f = τ and each jet's force inside the regular
    720-gon circumscribing its circle of radius t (HiGHS, through SciPy). Its optimum t_LP
    satisfies t_LP ≤ u ≤ t_LP / cos(π/720)."""
    cols = np.flatnonzero(np.repeat(available, 2))
    n = cols.size
    theta = 2.0 * np.pi * np.arange(SIDES) / SIDES
    rows = []
    for jet in range(n // 2):
        block = np.zeros((SIDES, n + 1))
        block[:, 2 * jet], block[:, 2 * jet + 1], block[:, n] = np.cos(theta), np.sin(theta), -1.0
        rows.append(block)
    a_eq = np.hstack([B[:, cols], np.zeros((3, 1))])
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    result = linprog(
        cost, A_ub=np.vstack(rows), b_ub=np.zeros(SIDES * n // 2), A_eq=a_eq,
        b_eq=tau / 20_000.0, bounds=[(None, None)] * (n + 1), method="highs",
    )  # fmt: skip
    assert result.success, result.message
    return float(result.x[n])


@pytest.mark.parametrize("case", cap.FAILURE_CASES)
def test_the_utilisation_agrees_with_an_independent_solver(case: str) -> None:
    rng = np.random.default_rng(7)
    available = cap.available_jets(case)
    for _ in range(10):
        tau = rng.normal(0.0, [20e3, 20e3, 4e5])
        u, f = cap.utilisation(B, tau, available, 20_000.0)
        np.testing.assert_allclose(B @ f, tau, rtol=1e-9, atol=1e-6)  # it balances the load
        assert np.all(f[np.repeat(~available, 2)] == 0.0)  # the lost jet does nothing
        t_lp = _reference(tau, available)
        assert t_lp * (1 - 1e-7) <= u <= t_lp / math.cos(math.pi / SIDES) * (1 + 1e-7)


def test_with_one_jet_left_a_load_off_its_range_is_unattainable() -> None:
    u, _ = cap.utilisation(B, np.array([1000.0, 0.0, 5e5]), np.array([True, False, False]), 2e4)
    assert u == math.inf


# ------------------------------------------------------------------ the static limit


def test_wind_alone_from_the_bow_is_held_until_it_equals_the_three_jets_together() -> None:
    """No drift, no current, J_max 15 kN: wind from the bow loads only surge (no yaw moment:
    sin 2γ = 0), and the three jets together deliver 3·J_max aft while balancing yaw (B and C
    push alike, A has no arm in surge): ½ρ_a·C_w·A_w·V² = 3·J_max at the limit."""
    params = P.replace(
        **{"waves.drift_mean": 0.0, "waves.drift_std": 0.0, "waves.drift_max": 0.0},
        **{"current.speed": 0.0, "current.std": 0.0, "thrust_max": 15_000.0},
    )
    w = params.wind
    expected = math.sqrt(3 * 15_000.0 / (0.5 * w.air_density * w.C_w * w.area))  # 21.17 m/s
    limit = cap.static_limit(params, 0.0, "intact", tolerance=1e-4)
    assert limit.wind_speed == pytest.approx(expected, abs=2e-4)
    assert limit.utilisation == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(limit.forces, [15_000.0, 0.0] * 3, rtol=1e-3, atol=20.0)


def test_a_failure_never_raises_a_limit() -> None:
    for degrees in range(0, 360, 30):
        theta = math.radians(degrees)
        intact = cap.static_limit(P, theta, "intact").wind_speed
        for jet in "ABC":
            assert cap.static_limit(P, theta, jet).wind_speed <= intact + 0.01, (degrees, jet)


@pytest.mark.parametrize("case", ["A", "B"])
def test_the_limit_is_continuous_in_direction(case: str) -> None:
    """At 2° steps around the compass the limit never jumps by more than 0.2 m/s (it varies by
    ≈ 1.6 m/s over the circle with a jet lost)."""
    limits = np.array(
        [cap.static_limit(P, math.radians(d), case).wind_speed for d in range(0, 362, 2)]
    )
    assert np.max(np.abs(np.diff(limits))) < 0.2
    assert np.ptp(limits) > 1.0  # it does depend on the direction


def test_an_unknown_failure_case_is_refused_naming_the_cases() -> None:
    with pytest.raises(ValueError, match=r"unknown failure case 'D': one of intact, A, B, C"):
        cap.available_jets("D")


@pytest.mark.parametrize("near", [None, 12.0, 12.4, 3.0, 20.0, 24.2])
def test_a_neighbours_limit_brackets_the_bisection_without_changing_its_answer(
    near: float | None,
) -> None:
    """Right, wrong or absent, the hint gives the limit to the tolerance."""
    params = PlantParams()
    plain = cap.static_limit(params, math.radians(140.0), "A")
    hinted = cap.static_limit(params, math.radians(140.0), "A", near=near)
    assert abs(hinted.wind_speed - plain.wind_speed) <= 0.01
    assert hinted.utilisation <= 1.0
