"""The pump-jets: step responses, rate limit, short-way turns, τ_c = B·f_c, energy, failure.

Spec (platform.md, Jets): J̇ = (sat(J_cmd) − J)/τ_J, τ_J = 1 s, J_max = 20 kN;
φ̇ = clamp(wrap(φ_cmd − φ)/τ_φ, ±0.84 rad/s), τ_φ = 1.25 s, φ reported in (−π, π].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numerics_support import params, settling_time, simulate

from fmus.numerics.geometry import column_positions, control_matrix, jet_forces, tau_from_jets
from fmus.numerics.kinematics import wrap_angle
from fmus.numerics.parameters import JETS

DEG = math.pi / 180.0


def _jets(name: str, values: Sequence[float]) -> dict[str, float]:
    return {f"{name}.{j}": v for j, v in zip(JETS, values, strict=True)}


# ---------------------------------------------------------------- step responses


def test_thrust_step_response_is_first_order_and_settles_in_4_s() -> None:
    J_c = 12_000.0
    p = params(calm=True)
    # Communication step 0.05 s = max_step: each RK4 step is one sample of the response.
    run = simulate(p, (J_c,) * 3, (0.0,) * 3, duration=8.0, dt=0.05)
    t, J = run.times, run.series("jet_thrust")
    ref = J_c * (1.0 - np.exp(-t / p.tau_thrust))
    # RK4 on J̇ = (J_c − J)/τ, h/τ = 0.05: local error (h/τ)^5/120 of J_c − J, so a global error
    # ≈ (t/τ)e^(−t/τ)·(h/τ)^4/120·J_c, at most ≈ 1.9e-8·J_c = 2.3e-4 N (measured 2.4e-4 N);
    # 1e-3 N.
    np.testing.assert_allclose(J, np.broadcast_to(ref[:, None], J.shape), rtol=0.0, atol=1e-3)
    for t_check in (0.5, 1.0, 2.0, 3.0, 4.0, 6.0):
        k = round(t_check / 0.05)
        assert J[k, 0] == pytest.approx(J_c * (1.0 - math.exp(-t_check)), abs=1e-3)
    assert J[80, 0] == pytest.approx(0.9817 * J_c, rel=1e-4)  # 1 − e^−4 = 0.9817 at 4 s
    # Settling to 2 %: τ_J·ln 50 = 3.912 s ("about 4 s" = 4τ). Sampled every 0.05 s, the first
    # sample inside the band for good is within one step after 3.912 s.
    t_s = settling_time(t, J[:, 0], J_c, 0.02 * J_c)
    assert 3.912 <= t_s <= 3.912 + 0.05
    assert t_s == pytest.approx(4.0, abs=0.1)


def test_small_angle_step_is_not_rate_limited_and_settles_in_5_s() -> None:
    step_rad = 0.5  # initial rate 0.5/1.25 = 0.4 rad/s, under the 0.84 rad/s limit
    p = params(calm=True)
    run = simulate(p, (0.0,) * 3, (step_rad,) * 3, duration=10.0, dt=0.05)
    t, phi = run.times, run.series("jet_angle")
    ref = step_rad * (1.0 - np.exp(-t / p.tau_angle))
    # RK4, h/τ_φ = 0.04: global error ≤ e^−1·(0.04)^4/120·0.5 rad = 4e-9 rad (measured
    # 4e-9 rad); 1e-8 rad is far below anything a jet can resolve.
    np.testing.assert_allclose(phi, np.broadcast_to(ref[:, None], phi.shape), rtol=0.0, atol=1e-8)
    rate = np.diff(phi[:, 0]) / np.diff(t)
    # The fastest sampled rate is the secant over the first 0.05 s, just under 0.4 rad/s.
    assert rate.max() <= 0.4 + 1e-12
    assert rate.max() == pytest.approx(0.4, rel=0.03)
    # τ_φ·ln 50 = 4.890 s ("about 5 s"), within one 0.05 s sample.
    t_s = settling_time(t, phi[:, 0], step_rad, 0.02 * step_rad)
    assert 4.890 <= t_s <= 4.890 + 0.05
    assert t_s == pytest.approx(5.0, abs=0.15)


def test_half_turn_is_rate_limited() -> None:
    target = math.pi - 0.01  # just short of π so the short way is unambiguous (+)
    p = params(calm=True)
    rate_max, tau = p.angle_rate_max, p.tau_angle
    dt = 0.01
    run = simulate(p, (0.0,) * 3, (target,) * 3, duration=12.0, dt=dt)
    t, phi = run.times, run.series("jet_angle")[:, 0]
    rate = np.diff(phi) / np.diff(t)
    # The rate limit holds to round-off (RK4 averages stage rates each ≤ 0.84 rad/s).
    assert np.all(np.abs(rate) <= rate_max + 1e-9)
    assert rate.max() == pytest.approx(rate_max, abs=1e-9)  # and it is reached
    # φ(t) ≤ 0.84·t: reaching the target takes at least (π − 0.01)/0.84 = 3.73 s.
    assert np.all(phi <= rate_max * t + 1e-9)
    # Closed form: a ramp at 0.84 rad/s until the error is 0.84·τ_φ = 1.05 rad, then the
    # exponential. RK4 meets the kink inside one step: measured 9e-7 rad at h = 0.01 s; 1e-5 rad.
    e1 = rate_max * tau
    t1 = (target - e1) / rate_max
    ref = np.where(t <= t1, rate_max * t, target - e1 * np.exp(-(t - t1) / tau))
    np.testing.assert_allclose(phi, ref, rtol=0.0, atol=1e-5)
    t_s = settling_time(t, phi, target, 0.02 * target)
    # 2 % settling: t1 + τ_φ·ln(1.05/(0.02·3.13)) = 6.002 s, well beyond π/0.84 = 3.74 s.
    assert t_s >= math.pi / rate_max
    assert t_s == pytest.approx(t1 + tau * math.log(e1 / (0.02 * target)), abs=dt)


def test_turn_across_pi_goes_the_short_way() -> None:
    start, command = 170.0 * DEG, -170.0 * DEG
    p = params(calm=True, **_jets("jet_angle0", (start,) * 3))
    run = simulate(p, (0.0,) * 3, (command,) * 3, duration=10.0, dt=0.05)
    phi = run.series("jet_angle")
    # Reported angles stay in (−π, π].
    assert np.all(phi > -math.pi)
    assert np.all(phi <= math.pi)
    # It never goes near 0: |φ| ≥ 170° throughout (it turns through 180° instead).
    assert np.all(np.abs(phi) >= start - 1e-12)
    # Unwrapped, the turn is monotone and +20°: the short way (the long way is −340°).
    steps = np.array(
        [[wrap_angle(b - a) for a, b in zip(r0, r1, strict=True)] for r0, r1 in pairwise(phi)]
    )
    assert np.all(steps >= 0.0)
    # After 10 s = 8 τ_φ the remaining error is 20°·e^−8 = 0.0067°: within 0.01°.
    np.testing.assert_allclose(steps.sum(axis=0), 20.0 * DEG, rtol=0.0, atol=0.01 * DEG)
    np.testing.assert_allclose(phi[-1], command, rtol=0.0, atol=0.01 * DEG)
    assert np.any(phi[:, 0] > 179.0 * DEG)
    assert np.any(phi[:, 0] < -179.0 * DEG)


# ---------------------------------------------------------------- τ_c = B·f_c

d_AG, d_DG, d_DC = 27.64, 13.82, 17.50
J = 10_000.0
H = math.pi / 2

# (thrusts, angles, expected (Fx, Fy, Nz)) written by hand from the geometry: jet i at
# A = (d_AG, 0), B = (−d_DG, d_DC), C = (−d_DG, −d_DC) pushes J·(sin φ, −cos φ), N = x·Fy − y·Fx.
HAND_CASES = [
    ((J, J, J), (H, H, H), (3 * J, 0.0, 0.0)),  # all push +x_b: no moment
    ((J, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -J, -d_AG * J)),  # A pushes −y_b ahead of G
    ((J, 0.0, 0.0), (math.pi, 0.0, 0.0), (0.0, J, d_AG * J)),  # A pushes +y_b
    ((J, 0.0, 0.0), (H, 0.0, 0.0), (J, 0.0, 0.0)),  # A pushes +x_b through G's axis
    ((0.0, J, 0.0), (0.0, 0.0, 0.0), (0.0, -J, d_DG * J)),  # B pushes −y_b behind G
    ((0.0, J, 0.0), (0.0, H, 0.0), (J, 0.0, -d_DC * J)),  # B (starboard) pushes +x_b
    ((0.0, 0.0, J), (0.0, 0.0, H), (J, 0.0, d_DC * J)),  # C (port) pushes +x_b
    ((0.0, 0.0, J), (0.0, 0.0, -H), (-J, 0.0, -d_DC * J)),  # C pushes −x_b
    ((0.0, J, J), (0.0, H, -H), (0.0, 0.0, -2 * d_DC * J)),  # B +x_b, C −x_b: a couple
    ((J, J / 2, J / 2), (math.pi, 0.0, 0.0), (0.0, 0.0, (d_AG + d_DG) * J)),  # pure yaw couple
    (
        (J, 0.0, 0.0),
        (math.pi / 6, 0.0, 0.0),
        (J / 2, -J * math.sqrt(3) / 2, -d_AG * J * math.sqrt(3) / 2),
    ),
    (
        (0.0, J, 0.0),
        (0.0, -3 * math.pi / 4, 0.0),
        (
            -J / math.sqrt(2),
            J / math.sqrt(2),
            -d_DG * J / math.sqrt(2) - d_DC * (-J / math.sqrt(2)),
        ),
    ),  # B toward −x_b, +y_b
]


@pytest.mark.parametrize(("thrust", "angle", "expected"), HAND_CASES)
def test_tau_c_hand_computed(
    thrust: tuple[float, float, float],
    angle: tuple[float, float, float],
    expected: tuple[float, float, float],
) -> None:
    p = params(calm=True, **_jets("jet_thrust0", thrust), **_jets("jet_angle0", angle))
    # Commands equal to the initial jet state: J̇ = φ̇ = 0 exactly, τ_c stays put.
    run = simulate(p, thrust, angle, duration=0.5, dt=0.25)
    for out in run.outs:
        # cos(π/2) = 6e-17 leaves ~1e-12 N of round-off on a 10 kN thrust; 1e-6 N / N·m.
        np.testing.assert_allclose(out.tau_c, expected, rtol=0.0, atol=1e-6)
        np.testing.assert_array_equal(out.jet_thrust, thrust)


def test_spec_geometry_numbers() -> None:
    # Isosceles triangle AB = AC = 45 m, BC = 35 m with G at its centroid; Σr² = 1758.4 m².
    # Tolerances: the spec gives d_AG, d_DG to 0.01 m, so the sides to ~0.02 m, Σr² to 0.1 m².
    pos = column_positions(d_AG, d_DG, d_DC)
    assert np.linalg.norm(pos[0] - pos[1]) == pytest.approx(45.0, abs=0.02)
    assert np.linalg.norm(pos[0] - pos[2]) == pytest.approx(45.0, abs=0.02)
    assert np.linalg.norm(pos[1] - pos[2]) == pytest.approx(35.0, abs=1e-12)
    np.testing.assert_allclose(pos.sum(axis=0), 0.0, atol=1e-12)  # G is the centroid
    assert float(np.sum(pos**2)) == pytest.approx(1758.4, abs=0.1)


@settings(max_examples=200, deadline=None)
@given(
    thrust=st.lists(st.floats(0.0, 20_000.0), min_size=3, max_size=3),
    angle=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
)
def test_tau_from_jets_equals_sum_of_jet_forces_and_moments(
    thrust: list[float], angle: list[float]
) -> None:
    pos = column_positions(d_AG, d_DG, d_DC)
    J_, phi = np.array(thrust), np.array(angle)
    tau = tau_from_jets(control_matrix(d_AG, d_DG, d_DC), J_, phi)
    f = np.stack([J_ * np.sin(phi), -J_ * np.cos(phi)], axis=1)  # spec: J·(sin φ, −cos φ)
    expected = [
        f[:, 0].sum(),
        f[:, 1].sum(),
        float(np.sum(pos[:, 0] * f[:, 1] - pos[:, 1] * f[:, 0])),
    ]
    # Round-off of sums of terms up to 20 kN × 27.64 m = 5.5e5 N·m: 1e-9 N / N·m.
    np.testing.assert_allclose(tau, expected, rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(jet_forces(J_, phi)[1::2], J_ * np.cos(phi))


# ---------------------------------------------------------------- energy integrals


@pytest.mark.parametrize("J_const", [20_000.0, 7_500.0])
def test_energy_integrals_at_constant_thrust(J_const: float) -> None:
    T = 10.0
    p = params(
        calm=True, **_jets("jet_thrust0", (J_const,) * 3), **_jets("jet_angle0", (0.3, -1.0, 2.0))
    )
    run = simulate(p, (J_const,) * 3, (0.3, -1.0, 2.0), duration=T, dt=0.5)
    e = run.outs[-1].energy
    disk = math.sqrt(2.0 * p.water_density * p.nozzle_area)
    expected = [3 * J_const**2 * T, 3 * J_const * T, 3 * J_const**1.5 / disk * T]
    # Constant integrands: RK4 integrates them exactly; only the 200-step sum rounds
    # (measured ≤ 1.6e-15 relative).
    np.testing.assert_allclose(e, expected, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(
        run.series("energy")[:, 0], 3 * J_const**2 * run.times, rtol=1e-9, atol=1e-6
    )
    if J_const == 20_000.0:
        # Saturated on all jets: 1200 kN²·s per second; Table I's 1.28e5 kN²·s = 106.7 s.
        assert e[0] / T / 1e6 == pytest.approx(1200.0, rel=1e-12)
        table_run = 1.28e5 / (e[0] / T / 1e6)  # [s]
        assert table_run == pytest.approx(106.7, abs=0.05)


def test_energy_integrals_follow_the_actual_thrust() -> None:
    # From J = 0 commanded to J_c: J(t) = J_c(1 − e^−t), so
    # ∫J dt = J_c(t − 1 + e^−t), ∫J² dt = J_c²(t − 2(1 − e^−t) + (1 − e^−2t)/2) per jet.
    J_c, T = 16_000.0, 6.0
    p = params(calm=True)
    run = simulate(p, (J_c,) * 3, (0.0,) * 3, duration=T, dt=0.05)
    e = run.outs[-1].energy
    x = math.exp(-T)
    impulse = 3 * J_c * (T - 1 + x)
    squared = 3 * J_c**2 * (T - 2 * (1 - x) + (1 - x * x) / 2)
    # The RK4 error of J (≤ 1.9e-8·J_c, see the step response) carries into the integrals:
    # ~2e-8 relative expected, measured 1.5e-8 (∫J²) and 1.6e-10 (∫J); 1e-7.
    assert e[1] == pytest.approx(impulse, rel=1e-7)
    assert e[0] == pytest.approx(squared, rel=1e-7)


# ---------------------------------------------------------------- limits for any command

commands = st.one_of(
    st.floats(-1e12, 1e12),
    st.sampled_from(
        [0.0, -0.0, 20_000.0, 20_000.000001, -1e-300, 1e300, -1e300, float(np.finfo(float).max)]
    ),
)
angles = st.one_of(
    st.floats(-1e6, 1e6),
    st.sampled_from(
        [math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 1e300, -1e300, math.nextafter(math.pi, 4.0)]
    ),
)


@settings(max_examples=40, deadline=None)
@given(
    schedule=st.lists(
        st.tuples(
            st.lists(commands, min_size=3, max_size=3), st.lists(angles, min_size=3, max_size=3)
        ),
        min_size=1,
        max_size=4,
    ),
    thrust0=st.lists(st.floats(0.0, 20_000.0), min_size=3, max_size=3),
    angle0=st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3),
    dt=st.sampled_from([0.05, 0.1, 0.13]),
)
def test_jet_limits_hold_for_any_command(
    schedule: list[tuple[list[float], list[float]]],
    thrust0: list[float],
    angle0: list[float],
    dt: float,
) -> None:
    p = params(calm=True, **_jets("jet_thrust0", thrust0), **_jets("jet_angle0", angle0))
    steps_per_cmd = 5

    def command(k: int, _t: float) -> tuple[list[float], list[float]]:
        return schedule[(k // steps_per_cmd) % len(schedule)]

    run = simulate(p, command, duration=dt * steps_per_cmd * len(schedule), dt=dt)
    thrust, phi = run.series("jet_thrust"), run.series("jet_angle")
    # Thrust in [0, J_max]: RK4 on the linear lag with h/τ ≤ 0.05 is a convex combination of
    # J and sat(J_cmd), exact up to one rounding; 1e-9 N.
    assert np.all(thrust >= -1e-9)
    assert np.all(thrust <= p.thrust_max + 1e-9)
    # Reported angle wrapped (closed bound here: see test_wrap_array_excludes_minus_pi).
    assert np.all(np.abs(phi) <= math.pi)
    dphi = np.vectorize(wrap_angle)(np.diff(phi, axis=0))
    rate = np.abs(dphi) / dt
    # Each RK4 stage rate is clamped to 0.84 rad/s, so the step's mean rate is too, up to the
    # round-off of wrapping angles near ±π (~1e-15 rad over dt ≥ 0.05 s): 1e-12 rad/s.
    assert np.all(rate <= p.angle_rate_max + 1e-12)


# ---------------------------------------------------------------- failure


@pytest.mark.parametrize("fail_time", [2.0, 2.03])
def test_jet_failure_decays_thrust_with_tau_and_clears_jet_ok(fail_time: float) -> None:
    J0 = 10_000.0
    p = params(calm=True, **_jets("jet_thrust0", (J0,) * 3), **{"jet_fail_time.B": fail_time})
    # Jet B is commanded to full thrust throughout: a failed jet ignores its command.
    run = simulate(p, (J0, 20_000.0, J0), (0.0,) * 3, duration=7.0, dt=0.05)
    t, J_, ok = run.times, run.series("jet_thrust"), run.series("jet_ok")
    before = t < fail_time - 1e-9
    ref_B = np.where(before, 20_000.0 - (20_000.0 - J0) * np.exp(-t), 0.0)
    J_fail = 20_000.0 - (20_000.0 - J0) * math.exp(-fail_time)
    ref_B = np.where(before, ref_B, J_fail * np.exp(-(t - fail_time) / p.tau_thrust))
    # RK4, h ≤ 0.05 s on a linear lag (the step is split at the failure time): global error
    # a few 1e-8 of the 10–20 kN swings (see the step response), measured 3.2e-4 N; 1e-3 N.
    np.testing.assert_allclose(J_[:, 1], ref_B, rtol=0.0, atol=1e-3)
    np.testing.assert_array_equal(J_[:, 0], J0)  # A and C untouched
    np.testing.assert_array_equal(J_[:, 2], J0)
    np.testing.assert_array_equal(ok[:, 1], t < fail_time - 1e-9)
    assert np.all(ok[:, [0, 2]])
    # Five time constants after the failure the thrust is under 1 % of its value at failure.
    assert J_[-1, 1] < 0.01 * J_fail
