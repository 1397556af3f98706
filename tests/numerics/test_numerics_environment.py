"""Environment magnitudes against the spec: wind, current, wave drift, Gauss–Markov, gusts.

Spec (platform.md, Environment): wind U = 7 m/s toward 30° with Harris gusts, ≈ 5 kN;
current 0.30 m/s toward 120° (Gauss–Markov, T 300 s, σ 0.05 m/s, clipped to [0, 0.514] m/s),
≈ 3 kN; wave drift toward 60°, mean 2 kN (Gauss–Markov, T 100 s, σ 1 kN, clipped to [0, 6 kN]).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numerics_support import params, simulate

from fmus.numerics.environment import GustField, gauss_markov_step, harris_spectrum, wind_load
from fmus.numerics.hydrodynamics import morison_drag
from fmus.numerics.plant import PlantModel, initial_state, outputs

DEG = math.pi / 180.0
ZERO = (0.0, 0.0, 0.0)


def _tau_env_at_t0(**flat: object) -> np.ndarray:
    p = params(rest=True, **flat)
    model = PlantModel.from_params(p)
    return outputs(model, initial_state(model, 0.0, np.random.default_rng(0))).tau_env


# ---------------------------------------------------------------- mean loads


@pytest.mark.parametrize("psi_deg", [0.0, 50.0, -130.0])
def test_mean_wind_load_at_rest(psi_deg: float) -> None:
    # Gusts off, drift off, platform at rest: the load is ½ρ_a·C_w·A_w·U² along the wind,
    # ½·1.224·1.0·164·49 = 4918 N (spec: "≈ 5 kN at 7 m/s"), toward 30° in {I}, and the yaw
    # moment ½ρ_a·C_N·A_w·L_w·U²·sin 2γ with γ = 30° − ψ the wind angle in {B}.
    psi = psi_deg * DEG
    tau = _tau_env_at_t0(
        **{"wind.gusts": False, "waves.drift_mean": 0.0, "waves.drift_std": 0.0, "initial.psi": psi}
    )
    force = 0.5 * 1.224 * 1.0 * 164.0 * 7.0**2
    gamma = 30.0 * DEG - psi
    # Closed form evaluated in the same double precision: 1e-9 relative is round-off only.
    assert math.hypot(tau[0], tau[1]) == pytest.approx(force, rel=1e-9)
    assert force == pytest.approx(5_000.0, abs=100.0)  # 4918 N: the spec's "≈ 5 kN"
    np.testing.assert_allclose(
        tau[:2], force * np.array([math.cos(gamma), math.sin(gamma)]), rtol=0.0, atol=1e-9 * force
    )
    N = 0.5 * 1.224 * 0.05 * 164.0 * 45.0 * 49.0 * math.sin(2 * gamma)
    assert tau[2] == pytest.approx(N, rel=1e-9, abs=1e-9)


def test_wind_load_is_from_the_relative_wind() -> None:
    # A platform moving with the wind (7 m/s toward 30°, heading 30°) feels no wind at all;
    # one at rest in a calm feels none either; one moving at 2 m/s in a calm feels 2 m/s of
    # head wind: ½ρ_a C_w A_w·4 = 401.5 N against its motion. Round-off only: 1e-9.
    assert np.all(
        wind_load(7.0, 30 * DEG, 30 * DEG, 7.0, 0.0, 1.224, 1.0, 164.0, 0.05, 45.0)
        == pytest.approx(0.0, abs=1e-9)
    )
    calm_moving = wind_load(0.0, 30 * DEG, 0.3, 0.0, 2.0, 1.224, 1.0, 164.0, 0.05, 45.0)
    assert calm_moving[:2] == pytest.approx([0.0, -0.5 * 1.224 * 164.0 * 4.0], abs=1e-9)


def test_current_drag_at_rest() -> None:
    # 3 columns · k_d · V_c² = 3·11 316·0.09 = 3055 N toward 120° (spec: "≈ 3 kN"), no moment
    # (G is the centroid of the columns, so equal column forces have no moment about it).
    p = params()
    model = PlantModel.from_params(p)
    V, beta = 0.3, 120.0 * DEG
    force = 3 * p.drag * V**2
    assert force == pytest.approx(3_000.0, abs=100.0)
    for psi in (0.0, 0.7):
        current_b = V * np.array([math.cos(beta - psi), math.sin(beta - psi)])
        q = morison_drag(p.drag, model.positions, np.zeros(3), current_b)
        # Round-off of a 3 kN sum: 1e-9 N (and the moment's cancelling terms ~1e-12 N·m).
        np.testing.assert_allclose(q[:2], force * current_b / V, rtol=0.0, atol=1e-9)
        assert abs(q[2]) < 1e-8


def test_current_drag_accelerates_the_platform_from_rest() -> None:
    # Through the plant: calm except the steady current (σ 0), at rest, ψ = 0, no thrust.
    # Over the first 0.01 s the platform gains 4e-5 m/s, changing the relative speed by 1.3e-4
    # and the drag by 2.6e-4 relative: the mean acceleration is force/m11 to within 3e-4.
    p = params(calm=True, rest=True, **{"current.speed": 0.3})
    run = simulate(p, ZERO, ZERO, duration=0.01, dt=0.01)
    force = 3 * p.drag * 0.3**2
    acc = run.outs[-1].velocity[:2] / 0.01
    expected = force / run.model.m11 * np.array([math.cos(120 * DEG), math.sin(120 * DEG)])
    np.testing.assert_allclose(acc, expected, rtol=3e-4)
    # The current is not part of tau_env (interfaces.md: "wind + wave load").
    np.testing.assert_array_equal(run.outs[0].tau_env, 0.0)


def test_mean_wave_drift_at_rest() -> None:
    # Wind off: tau_env at t0 is the drift at its mean, 2 kN toward 60° in {I}. Round-off: 1e-9.
    for psi in (0.0, -0.4):
        tau = _tau_env_at_t0(**{"wind.speed": 0.0, "wind.gusts": False, "initial.psi": psi})
        a = 60.0 * DEG - psi
        np.testing.assert_allclose(
            tau, [2000 * math.cos(a), 2000 * math.sin(a), 0.0], rtol=0.0, atol=1e-9
        )


def test_default_environment_total_near_10_kN() -> None:
    # Spec: "the default environment stays near 10 kN in total": 4.9 + 3.1 + 2.0 kN of means.
    total = 0.5 * 1.224 * 164.0 * 49.0 + 3 * 11_316.0 * 0.09 + 2000.0
    assert total == pytest.approx(10_000.0, rel=0.01)


# ---------------------------------------------------------------- Gauss–Markov processes


def test_gauss_markov_processes_over_a_long_plant_run() -> None:
    # Long run cheaply: the environment is sampled every 10 s (the exact update makes the
    # unclipped process the same whatever the sampling clock), the jets slowed to τ = 10 s so
    # max_step can be 10 s (one RK4 step per sample; the platform drifts at < 0.5 m/s, whose
    # drag time scale of > 45 s keeps RK4 stable and accurate enough for this test).
    T_run, dt = 100_000.0, 10.0
    p = params(
        environment_period=dt,
        sensor_period=dt,
        max_step=dt,
        tau_thrust=dt,
        tau_angle=dt,
        **{"wind.gusts": False},
    )
    run = simulate(p, ZERO, ZERO, duration=T_run, dt=dt, with_outputs=False)
    current = np.array([s.current_speed for s in run.states])
    drift = np.array([s.drift_force for s in run.states])
    # Bounds: the clips of the spec.
    assert current.min() >= 0.0
    assert current.max() <= 0.514
    assert drift.min() >= 0.0
    assert drift.max() <= 6000.0
    # A first-order Gauss–Markov process has ~D/(2T) independent samples over a duration D:
    # 167 for the current (T 300 s), 500 for the drift (T 100 s). The sample mean's standard
    # error is σ/√n_eff, the sample std's about σ/√(2 n_eff); tolerances are 4 standard errors.
    n_cur, n_drift = T_run / (2 * 300.0), T_run / (2 * 100.0)
    assert current.mean() == pytest.approx(0.30, abs=4 * 0.05 / math.sqrt(n_cur))  # ±0.016 m/s
    assert current.std() == pytest.approx(0.05, abs=4 * 0.05 / math.sqrt(2 * n_cur))  # ±0.011
    # The drift is clipped at 0, 2σ below its mean: the clip lifts the stationary mean to
    # ≈ 2034 N and trims the std to ≈ 960 N at this 10 s clock (≈ 2053 N and 944 N at the
    # default 0.1 s: the clipped law depends a little on the clock), inside the ±179 N and
    # ±126 N (4 standard errors) below. Measured here: 2016 N and 925 N; current 0.300, 0.052.
    assert drift.mean() == pytest.approx(2000.0, abs=4 * 1000 / math.sqrt(n_drift))
    assert drift.std() == pytest.approx(1000.0, abs=4 * 1000 / math.sqrt(2 * n_drift))
    assert np.count_nonzero(drift == 0.0) > 0  # the lower clip is really reached


def test_gauss_markov_clips_hold_when_the_noise_is_large() -> None:
    # A short run at the default 0.1 s sampling with σ far above the clips: the bounds hold at
    # every sample and both ends are reached.
    p = params(
        **{
            "current.std": 2.0,
            "current.time_constant": 1.0,
            "waves.drift_std": 50_000.0,
            "waves.drift_time_constant": 1.0,
            "sensor_period": 1.0,
        }
    )
    run = simulate(p, ZERO, ZERO, duration=20.0, dt=0.1)
    current = np.array([s.current_speed for s in run.states])
    drift = np.array([s.drift_force for s in run.states])
    assert current.min() == 0.0
    assert current.max() == 0.514
    assert drift.min() == 0.0
    assert drift.max() == 6000.0


def test_gauss_markov_step_is_exact_whatever_the_clock() -> None:
    # 4000 independent chains from mean + 3σ: after T the law is N(mean + 3σ e^−1, σ²(1 − e^−2))
    # whether taken in one step of T or in 10 steps of T/10 (unclipped).
    mean, std, T = 0.3, 0.05, 300.0
    n = 4000
    rng = np.random.default_rng(7)
    one = np.array([gauss_markov_step(mean + 3 * std, mean, std, T, T, rng) for _ in range(n)])
    ten = np.empty(n)
    for i in range(n):
        x = mean + 3 * std
        for _ in range(10):
            x = gauss_markov_step(x, mean, std, T, T / 10, rng)
        ten[i] = x
    m_ref, s_ref = mean + 3 * std * math.exp(-1), std * math.sqrt(1 - math.exp(-2))
    for sample in (one, ten):
        # n independent draws: standard errors s/√n = 7e-4 (mean) and s/√(2n) = 5e-4 (std);
        # 5 standard errors.
        assert sample.mean() == pytest.approx(m_ref, abs=5 * s_ref / math.sqrt(n))
        assert sample.std() == pytest.approx(s_ref, abs=5 * s_ref / math.sqrt(2 * n))


# ---------------------------------------------------------------- gusts


def _harris_band_std(U: float, kappa: float, L: float, f_min: float, f_max: float) -> float:
    """√∫S df over [f_min, f_max] by the trapezoid rule on 200 001 log-spaced points."""
    lf = np.linspace(math.log(f_min), math.log(f_max), 200_001)
    f = np.exp(lf)
    return math.sqrt(float(np.trapezoid(harris_spectrum(f, U, kappa, L) * f, lf)))


def test_gust_std_matches_the_harris_band_integral() -> None:
    p = params()
    w = p.wind
    band = _harris_band_std(w.speed, w.kappa, w.harris_length, w.f_min, w.f_max)
    model = PlantModel.from_params(p)
    gusts = initial_state(model, 0.0, np.random.default_rng(p.seed)).gusts
    # The 64-cosine realisation carries the band's variance: midpoint rule on log bins, within
    # 1 % (measured 0.02 %).
    assert gusts.std() == pytest.approx(band, rel=0.01)
    assert len(gusts.amplitude) == 64
    # The band 0.002–0.5 Hz of the spec's own formula holds σ_g = 0.824 m/s at 7 m/s. The
    # spec's "σ_g ≈ 0.9 m/s" is the full-spectrum figure: ∫0^∞ S df = 4κU²·1.669, σ = 0.92 m/s.
    assert band == pytest.approx(0.824, abs=0.001)
    full = math.sqrt(4 * w.kappa * w.speed**2 * 1.669)
    assert full == pytest.approx(0.92, abs=0.005)
    # The closed form of the full integral: ∫0^∞ (2 + x²)^(−5/6) dx = 2^(−1/3)·B(1/2, 1/3)/2.
    # Checked against the trapezoid rule on a very wide band (the tail beyond 1e4 Hz is <1e-4).
    assert _harris_band_std(w.speed, w.kappa, w.harris_length, 1e-9, 1e4) == pytest.approx(
        full, rel=1e-3
    )


def test_gust_sample_std_over_a_long_time() -> None:
    p = params()
    model = PlantModel.from_params(p)
    gusts: GustField = initial_state(model, 0.0, np.random.default_rng(p.seed)).gusts
    # Sample V_g at 40 000 random times over 1e7 s. The time average of V_g² converges to
    # Σa²/2 once T ≫ 1/Δf_min = 5.5e3 s (bias ~1e-4); the Monte-Carlo standard error of the
    # std is σ/√(2n) = 0.35 %: 1.5 % is 4 standard errors.
    t = np.random.default_rng(11).uniform(0.0, 1e7, 40_000)
    v = np.array([gusts(ti) for ti in t])
    assert v.std() == pytest.approx(gusts.std(), rel=0.015)
    assert v.mean() == pytest.approx(0.0, abs=4 * gusts.std() / math.sqrt(len(t)))


def test_gusts_add_to_the_mean_wind_in_the_load() -> None:
    # At rest, heading 0, drift off, gusts on: |force| = ½ρ_a C_w A_w (U + V_g(t))² at any time.
    p = params(rest=True, **{"waves.drift_mean": 0.0, "waves.drift_std": 0.0})
    run = simulate(p, ZERO, ZERO, duration=2.0, dt=0.5)
    gusts = run.states[0].gusts
    for t, s, out in zip(run.times, run.states, run.outs, strict=True):
        vel = s.x[3:5]  # the wind pushes the platform; the load uses the relative wind
        V = p.wind.speed + gusts(t)
        rel = V * np.array([math.cos(30 * DEG - s.x[2]), math.sin(30 * DEG - s.x[2])]) - vel
        force = 0.5 * 1.224 * 164.0 * float(rel @ rel)
        # Round-off only: 1e-9 relative.
        assert math.hypot(*out.tau_env[:2]) == pytest.approx(force, rel=1e-9)
