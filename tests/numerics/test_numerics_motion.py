"""Analytic answers for the platform's motion: drag-only free decay, top speed, free spin.

Every run here has the environment off (``CALM``) and zero thrust unless stated, so the only
loads are the columns' Morison drag, the air drag of the platform's own motion through still
air (the spec's relative wind at zero wind speed) and the Coriolis load.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numerics_support import params, simulate

from fmus.numerics.kinematics import rotation

ZERO = (0.0, 0.0, 0.0)


def _free_decay(u0: float, k: float, m11: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u(t), x(t) − x0 of m11·u̇ = −k·u² from u(0) = u0 > 0."""
    a = k * u0 / m11
    return u0 / (1.0 + a * t), (m11 / k) * np.log1p(a * t)


@pytest.mark.parametrize("u0", [0.3, 2.0])
def test_free_decay_drag_only_matches_closed_form(u0: float) -> None:
    # Air drag off (wind.area 0): only 3 columns of quadratic drag, m11·u̇ = −3·k_d·u².
    p = params(
        calm=True,
        rest=True,
        **{
            "initial.x": 5.0,
            "initial.y": -3.0,
            "initial.u": u0,
            "wind.area": 0.0,
            "sensor_period": 1.0,
            "environment_period": 1.0,
        },
    )
    run = simulate(p, ZERO, ZERO, duration=40.0, dt=1.0)
    u_ref, dx_ref = _free_decay(u0, 3.0 * p.drag, run.model.m11, run.times)
    pose, vel = run.series("pose"), run.series("velocity")
    # RK4 at h = 0.05 s on a smooth ODE with time scale m11/(3 k_d u0) ≥ 11 s, over 40 s:
    # measured relative errors ≤ 2.5e-12 (u) and ≤ 2.4e-11 (x − x0), both at u0 = 2 m/s;
    # 1e-9 (the brief's figure) leaves room for other CPUs and numpy builds.
    np.testing.assert_allclose(vel[:, 0], u_ref, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(pose[1:, 0] - 5.0, dx_ref[1:], rtol=1e-9, atol=0.0)
    # Pure surge with ψ = 0: no sway, yaw or heading arises at all (nothing couples them).
    assert np.all(pose[:, 1] == -3.0)
    assert np.all(pose[:, 2] == 0.0)
    assert np.all(vel[:, 1:] == 0.0)


def test_free_decay_includes_air_drag_of_own_motion() -> None:
    # With the default wind area, "no wind" (speed 0) still leaves the relative wind −ν: the
    # air drags the moving platform with ½ρ_a·C_w·A_w = 100.4 N·s²/m², 0.3 % of 3·k_d. The
    # closed form holds with k = 3·k_d + ½ρ_a·C_w·A_w.
    u0 = 1.0
    p = params(
        calm=True, rest=True, **{"initial.u": u0, "sensor_period": 1.0, "environment_period": 1.0}
    )
    run = simulate(p, ZERO, ZERO, duration=40.0, dt=1.0)
    w = p.wind
    k = 3.0 * p.drag + 0.5 * w.air_density * w.C_w * w.area
    u_ref, dx_ref = _free_decay(u0, k, run.model.m11, run.times)
    vel, pose = run.series("velocity"), run.series("pose")
    # Same RK4 budget as above (measured 1.6e-13 (u) and 1.7e-12 (x) relative).
    np.testing.assert_allclose(vel[:, 0], u_ref, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(pose[1:, 0], dx_ref[1:], rtol=1e-9, atol=0.0)
    # Column drag alone would be 0.19 % off at the end: the air term is really there.
    u_cols, _ = _free_decay(u0, 3.0 * p.drag, run.model.m11, run.times)
    assert vel[-1, 0] / u_cols[-1] - 1.0 < -1e-3


def test_top_speed_at_full_thrust() -> None:
    # Spec: "at 1 m/s the three columns give ≈ 34 kN: with 60 kN of thrust the top speed is
    # ≈ 1.33 m/s". All jets start at and hold J_max at φ = π/2, pushing +x_b; ψ = 0, so from
    # rest m11·u̇ = F − k·u²: u(t) = u_top·tanh(t/T), x(t) = u_top·T·ln cosh(t/T),
    # u_top = √(F/k), T = m11/√(F·k).
    p = params(
        calm=True,
        rest=True,
        **{f"jet_thrust0.{j}": 20_000.0 for j in "ABC"},
        **{f"jet_angle0.{j}": math.pi / 2 for j in "ABC"},
        sensor_period=1.0,
        environment_period=1.0,
    )
    run = simulate(p, (20_000.0,) * 3, (math.pi / 2,) * 3, duration=60.0, dt=1.0)
    w = p.wind
    k = 3.0 * p.drag + 0.5 * w.air_density * w.C_w * w.area
    F = 60_000.0
    u_top, T = math.sqrt(F / k), run.model.m11 / math.sqrt(F * k)
    t = run.times
    # 3 columns at 1 m/s: 3·11 316 = 33 948 N ≈ 34 kN (spec).
    assert 3.0 * p.drag == pytest.approx(34_000.0, abs=100.0)
    assert u_top == pytest.approx(1.33, abs=0.005)  # 1.327 m/s with the air drag, 1.329 without
    # RK4 at h = 0.05 s on a smooth ODE with time scale T = 17 s: measured relative errors
    # 1.4e-12 (u) and 1.2e-12 (x); 1e-9 relative as in the free decay.
    np.testing.assert_allclose(
        run.series("velocity")[:, 0], u_top * np.tanh(t / T), rtol=1e-9, atol=0.0
    )
    np.testing.assert_allclose(
        run.series("pose")[:, 0], u_top * T * np.log(np.cosh(t / T)), rtol=1e-9, atol=0.0
    )
    # After 60 s = 3.5 T the platform is within 0.2 % of its top speed (1 − tanh 3.5 = 0.17 %).
    assert run.series("velocity")[-1, 0] == pytest.approx(u_top, rel=2e-3)


def test_free_spin_keeps_inertial_velocity_constant() -> None:
    # No drag (columns and air off), no thrust: the Coriolis load alone. For M = diag(m, m, I)
    # the body velocity then rotates at −r, so R(ψ)·(u, v) is constant and G moves in a
    # straight line at constant speed while the platform spins: the sign check of c(ν).
    u0, v0, r0, psi0 = 0.6, -0.3, 0.04, 0.3
    p = params(
        calm=True,
        rest=True,
        drag=0.0,
        **{
            "wind.area": 0.0,
            "initial.u": u0,
            "initial.v": v0,
            "initial.r": r0,
            "initial.psi": psi0,
            "sensor_period": 1.0,
            "environment_period": 1.0,
        },
    )
    run = simulate(p, ZERO, ZERO, duration=30.0, dt=1.0)
    v_inertial = rotation(psi0) @ np.array([u0, v0])
    pose, vel = run.series("pose"), run.series("velocity")
    t = run.times
    # r is constant (no yaw moment) and ψ = ψ0 + r t exactly up to round-off.
    assert np.all(vel[:, 2] == r0)
    np.testing.assert_allclose(np.unwrap(pose[:, 2]), psi0 + r0 * t, rtol=0.0, atol=1e-12)
    # RK4 phase error per step ~ (r h)^5/120 = 3e-16 rad: over 30 s the position is exact to
    # round-off; 1e-9 m is a generous bound (measured 4.5e-12 m).
    np.testing.assert_allclose(pose[:, 0], v_inertial[0] * t, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(pose[:, 1], v_inertial[1] * t, rtol=0.0, atol=1e-9)
    for psi, nu in zip(pose[:, 2], vel, strict=True):
        np.testing.assert_allclose(rotation(psi) @ nu[:2], v_inertial, rtol=0.0, atol=1e-12)
