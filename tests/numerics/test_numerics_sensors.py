"""Sensors: noise bounds, hold between samples, statistics, GNSS dropout.

Spec (platform.md, Sensors): x, y + U(−1 m, 1 m), ψ + U(−1°, 1°), u, v + N(0, 0.05 m/s),
r + N(0, 0.1°/s), drawn every sensor_period = 0.1 s and held between draws; GNSS dropout holds
the position outputs and clears gnss_ok over [start, start + duration).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numerics_support import params, simulate

from fmus.numerics.kinematics import wrap_angle
from fmus.numerics.sensors import draw_noise

DEG = math.pi / 180.0
ZERO = (0.0, 0.0, 0.0)


def _noise(run_outs: list) -> np.ndarray:
    """(n_x, n_y, n_ψ, n_u, n_v, n_r) as seen on the outputs, one row per output."""
    rows = []
    for o in run_outs:
        n_xy = o.pose_meas[:2] - o.pose[:2]
        n_psi = wrap_angle(o.pose_meas[2] - o.pose[2])
        rows.append([*n_xy, n_psi, *(o.velocity_meas - o.velocity)])
    return np.array(rows)


def test_noise_is_bounded_and_held_between_samples() -> None:
    # Default plant (moving, gusts, current): communication every 0.02 s, 5 per sensor sample.
    p = params()
    run = simulate(p, ZERO, ZERO, duration=6.0, dt=0.02)
    n = _noise(run.outs)
    # Uniform bounds, up to the round-off of (pose + n) − pose at |pose| ≈ 30 m: 1e-12 m, rad.
    assert np.all(np.abs(n[:, :2]) <= p.noise.position + 1e-12)
    assert np.all(np.abs(n[:, 2]) <= p.noise.heading + 1e-12)
    # Held: inside each sensor period [0.1 k, 0.1 (k + 1)) the noise is one sample, so outputs
    # differ only by the true motion (again up to 1e-12 of round-off).
    k = np.floor(run.times / p.sensor_period + 1e-6).astype(int)
    for sample in np.unique(k):
        rows = n[k == sample]
        np.testing.assert_allclose(rows, np.broadcast_to(rows[0], rows.shape), rtol=0.0, atol=1e-12)
    # ... and it does change from one sample to the next (60 samples, all distinct).
    firsts = np.array([n[k == s][0] for s in np.unique(k)])
    assert len(np.unique(firsts[:, 0])) == len(firsts)
    # The true pose moves between two outputs of one sample while the noise does not.
    assert not np.array_equal(run.outs[1].pose, run.outs[2].pose)


def test_noise_statistics_in_the_plant() -> None:
    # 2001 sensor samples (200 s at 0.1 s). Uniform on ±b: std b/√3, and the sample std's
    # relative standard error is √(1/5)/√n (from Var X² = 4b⁴/45): 0.7 % for x, y pooled
    # (n = 4002), 1.0 % for ψ. Gaussian: 1/√(2n): 1.1 % for u, v pooled, 1.6 % for r.
    # 7 % is at least 4.4 standard errors for every one of them.
    p = params(calm=True, max_step=0.1, environment_period=1.0)
    run = simulate(p, ZERO, ZERO, duration=200.0, dt=0.1)
    n = _noise(run.outs)
    b_pos, b_psi = p.noise.position, p.noise.heading
    assert np.std(n[:, :2]) == pytest.approx(b_pos / math.sqrt(3), rel=0.07)
    assert np.std(n[:, 2]) == pytest.approx(b_psi / math.sqrt(3), rel=0.07)
    assert np.std(n[:, 3:5]) == pytest.approx(p.noise.velocity, rel=0.07)
    assert np.std(n[:, 5]) == pytest.approx(p.noise.yaw_rate, rel=0.07)
    # Means zero within 4 standard errors (std/√n).
    for col, s in (
        (0, b_pos / math.sqrt(3)),
        (2, b_psi / math.sqrt(3)),
        (3, p.noise.velocity),
        (5, p.noise.yaw_rate),
    ):
        assert abs(n[:, col].mean()) <= 4 * s / math.sqrt(len(n))
    # The heading noise is in radians and is the spec's ±1°: it fills most of the band.
    assert np.max(np.abs(n[:, 2])) == pytest.approx(1.0 * DEG, rel=0.01)
    assert np.max(np.abs(n[:, :2])) == pytest.approx(1.0, rel=0.01)


def test_draw_noise_statistics() -> None:
    # 40 000 draws: standard errors of the std ~0.22 % (uniform), 0.35 % (Gaussian): 1.5 %.
    rng = np.random.default_rng(3)
    n = np.array([draw_noise(2.0, 0.5, 0.3, 0.01, rng) for _ in range(40_000)])
    np.testing.assert_allclose(
        n.std(axis=0),
        [2 / math.sqrt(3), 2 / math.sqrt(3), 0.5 / math.sqrt(3), 0.3, 0.3, 0.01],
        rtol=0.015,
    )
    assert np.all(np.abs(n[:, :2]) <= 2.0)
    assert np.all(np.abs(n[:, 2]) <= 0.5)


def test_zero_noise_gives_exact_measurements() -> None:
    p = params(
        **{
            "noise.position": 0.0,
            "noise.heading": 0.0,
            "noise.velocity": 0.0,
            "noise.yaw_rate": 0.0,
        }
    )
    run = simulate(p, ZERO, ZERO, duration=1.0, dt=0.1)
    for o in run.outs:
        np.testing.assert_array_equal(o.pose_meas, o.pose)
        np.testing.assert_array_equal(o.velocity_meas, o.velocity)


@pytest.mark.parametrize(("start", "duration", "dt"), [(2.0, 1.5, 0.05), (2.03, 1.5, 0.01)])
def test_gnss_dropout_holds_position_for_exactly_start_to_end(
    start: float, duration: float, dt: float
) -> None:
    base = params()
    dropped = base.replace(**{"gnss_dropout.start": start, "gnss_dropout.duration": duration})
    ref = simulate(base, ZERO, ZERO, duration=5.0, dt=dt)
    run = simulate(dropped, ZERO, ZERO, duration=5.0, dt=dt)
    t = run.times
    # The times come from k·dt; 1e-9 s decides "inside" the way the plant does.
    lost = (t >= start - 1e-9) & (t < start + duration - 1e-9)
    assert lost.sum() == round(duration / dt)
    ok = np.array([o.gnss_ok for o in run.outs])
    np.testing.assert_array_equal(ok, ~lost)
    held = np.array([o.pose_meas[:2] for o in run.outs])[lost]
    # Held: one value throughout, bit for bit, while the platform (u0 = 0.1 m/s) moves.
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))
    i0 = int(np.argmax(lost))
    # The held value is the measurement at the start of the dropout: what the run without a
    # dropout measures there (same draws, same steps: bit for bit).
    np.testing.assert_array_equal(held[0], ref.outs[i0].pose_meas[:2])
    for o, r, lo in zip(run.outs, ref.outs, lost, strict=True):
        # A dropout changes nothing else: heading, velocities, true pose, the random draws.
        np.testing.assert_array_equal(o.pose, r.pose)
        np.testing.assert_array_equal(o.pose_meas[2], r.pose_meas[2])
        np.testing.assert_array_equal(o.velocity_meas, r.velocity_meas)
        if not lo:
            np.testing.assert_array_equal(o.pose_meas, r.pose_meas)
    assert not np.array_equal(run.outs[i0].pose[:2], run.outs[i0 + 10].pose[:2])
