"""Invariants (hypothesis): rotations, angle wrapping, the mass matrix, kinetic energy, purity
(no function changes its inputs) and reproducibility (seeded, independent of the step).
"""

from __future__ import annotations

import copy
import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from numerics_support import Run, params, simulate

from fmus.numerics.environment import GustField, gauss_markov_step, harris_spectrum, wind_load
from fmus.numerics.geometry import column_positions, control_matrix, jet_forces, tau_from_jets
from fmus.numerics.hydrodynamics import coriolis, drag_jacobian_rows, mass_diagonal, morison_drag
from fmus.numerics.jets import angle_rate, thrust_rate, wrap1, wrap_array
from fmus.numerics.kinematics import rotation, wrap_angle
from fmus.numerics.parameters import flatten, from_flat
from fmus.numerics.plant import PlantModel, PlantParams, PlantState, initial_state, outputs, step

finite = st.floats(allow_nan=False, allow_infinity=False)
moderate = st.floats(-1e9, 1e9)
ZERO = (0.0, 0.0, 0.0)


# ---------------------------------------------------------------- rotations and wrapping


@settings(max_examples=300, deadline=None)
@given(psi=finite)
def test_rotation_is_orthonormal_with_det_one(psi: float) -> None:
    R = rotation(psi)
    # cos and sin are each correctly rounded to ~1 ulp: RᵀR = I and det R = 1 to ~4e-16.
    np.testing.assert_allclose(R.T @ R, np.eye(2), rtol=0.0, atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
    # R maps {B} to {I} as the kinematics (1): ẋ = cψ·u − sψ·v, ẏ = sψ·u + cψ·v.
    np.testing.assert_array_equal(R @ np.array([1.0, 0.0]), [math.cos(psi), math.sin(psi)])
    np.testing.assert_array_equal(R @ np.array([0.0, 1.0]), [-math.sin(psi), math.cos(psi)])


def _is_multiple_of_two_pi(delta: float, scale: float) -> bool:
    """Whether ``delta`` is k·2π up to the round-off of numbers of size ``scale``."""
    k = round(delta / (2 * math.pi))
    return abs(delta - k * 2 * math.pi) <= 8 * math.ulp(max(scale, 2 * math.pi))


@settings(max_examples=500, deadline=None)
@given(angle=moderate)
@example(angle=math.pi)
@example(angle=-math.pi)
@example(angle=3 * math.pi)
@example(angle=math.nextafter(math.pi, 4.0))
@example(angle=math.nextafter(-math.pi, -4.0))
@example(angle=0.0)
def test_wrap_angle_lands_in_half_open_interval(angle: float) -> None:
    w = wrap_angle(angle)
    assert -math.pi < w <= math.pi
    # A multiple of 2π away, up to the round-off of |angle| ≤ 1e9 (8 ulp of the input).
    assert _is_multiple_of_two_pi(angle - w, abs(angle))


@settings(max_examples=300, deadline=None)
@given(angles=st.lists(moderate, min_size=1, max_size=20))
@example(angles=[math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0, 2 * math.pi])
def test_wrap_array_lands_in_minus_pi_pi_and_agrees_with_wrap_angle(angles: list[float]) -> None:
    a = np.array(angles)
    w = wrap_array(a)
    # Closed interval here: the open end is test_wrap_array_excludes_minus_pi (a known bug).
    assert np.all(w >= -math.pi)
    assert np.all(w <= math.pi)
    for ai, wi in zip(a, w, strict=True):
        assert _is_multiple_of_two_pi(float(ai - wi), abs(float(ai)))
        # Same angle as wrap_angle's, up to the round-off of the input (or ±π vs ∓π).
        d = abs(wrap_angle(float(wi) - wrap_angle(float(ai))))
        assert d <= 8 * math.ulp(max(abs(float(ai)), 2 * math.pi))


def test_wrap_array_excludes_minus_pi() -> None:
    # jets.wrap_array docstring and platform.md: angles wrapped to (−π, π]; wrap_angle maps −π
    # to π explicitly, wrap_array does not. The reported jet angle goes through wrap_array.
    a = np.array([math.nextafter(math.pi, 4.0)])  # 3.1415926535897936, 1 ulp above π
    w = wrap_array(a)
    assert wrap_angle(float(a[0])) > -math.pi  # wrap_angle gets it right: −3.1415926535897927
    assert np.all(w > -math.pi), w


# ---------------------------------------------------------------- mass matrix

positive = st.floats(1e-3, 1e12)


@settings(max_examples=100, deadline=None)
@given(
    mass=positive,
    added_mass=st.floats(0.0, 1e12),
    inertia=positive,
    d_AG=st.floats(0.1, 500.0),
    d_DG=st.floats(0.1, 500.0),
    d_DC=st.floats(0.1, 500.0),
)
def test_mass_matrix_symmetric_positive_definite(
    mass: float, added_mass: float, inertia: float, d_AG: float, d_DG: float, d_DC: float
) -> None:
    p = PlantParams().replace(
        mass=mass, added_mass=added_mass, inertia_zz=inertia, d_AG=d_AG, d_DG=d_DG, d_DC=d_DC
    )
    model = PlantModel.from_params(p)
    M = np.diag([model.m11, model.m11, model.m33])
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0.0)
    # m11 = m + 3 m_a, m33 = I_zz + m_a Σr², Σr² = d_AG² + 2(d_DG² + d_DC²); round-off 1e-12.
    assert model.m11 == pytest.approx(mass + 3 * added_mass, rel=1e-12)
    sum_r2 = d_AG**2 + 2 * (d_DG**2 + d_DC**2)
    assert model.m33 == pytest.approx(inertia + added_mass * sum_r2, rel=1e-12)


def test_default_mass_matrix_matches_spec() -> None:
    model = PlantModel.from_params(PlantParams())
    # Spec: m_a = 113.3 t, m11 = 764.9 t (computed from the rounded m_a; exactly 765.0 t),
    # m33 = 3.48e8 kg·m² (three significant figures).
    assert model.params.added_mass == pytest.approx(113_300.0, abs=50.0)
    assert model.m11 == pytest.approx(764_900.0, abs=150.0)
    assert model.m33 == pytest.approx(3.48e8, abs=0.005e8)


# ---------------------------------------------------------------- kinetic energy


@settings(max_examples=12, deadline=None)
@given(
    u=st.floats(-2.0, 2.0),
    v=st.floats(-2.0, 2.0),
    r=st.floats(-0.05, 0.05),
    psi=st.floats(-math.pi, math.pi),
    coriolis_on=st.booleans(),
)
def test_kinetic_energy_never_grows_without_thrust_or_environment(
    u: float, v: float, r: float, psi: float, coriolis_on: bool
) -> None:
    p = params(
        calm=True,
        rest=True,
        coriolis=coriolis_on,
        **{"initial.u": u, "initial.v": v, "initial.r": r, "initial.psi": psi},
    )
    run = simulate(p, ZERO, ZERO, duration=10.0, dt=0.05)  # one RK4 step per output
    m11, m33 = run.model.m11, run.model.m33
    nu = run.series("velocity")
    E = 0.5 * (m11 * nu[:, 0] ** 2 + m11 * nu[:, 1] ** 2 + m33 * nu[:, 2] ** 2)
    # Drag (columns and air) only dissipates and c(ν) does no work, so E is non-increasing;
    # RK4 may only add round-off: 1e-13 of E (a few ulp over the 3-term sum) plus 1e-9 J.
    assert np.all(np.diff(E) <= 1e-13 * E[:-1] + 1e-9)


# ---------------------------------------------------------------- no input is changed


def _snapshot(state: PlantState) -> dict[str, object]:
    return {f.name: copy.deepcopy(getattr(state, f.name)) for f in fields(state)}


def _assert_same(state: PlantState, snap: dict[str, object]) -> None:
    for name, before in snap.items():
        now = getattr(state, name)
        if isinstance(before, GustField):
            assert isinstance(now, GustField)
            for a in ("omega", "amplitude", "phase"):
                np.testing.assert_array_equal(getattr(now, a), getattr(before, a))
        elif isinstance(before, np.ndarray):
            np.testing.assert_array_equal(now, before)
        else:
            assert now == before, name


vec3 = st.lists(st.floats(-1e4, 1e4), min_size=3, max_size=3)


@settings(max_examples=15, deadline=None)
@given(thrust=vec3, angle=vec3, dt=st.sampled_from([0.05, 0.1, 0.37]))
def test_step_and_outputs_do_not_mutate_their_inputs(
    thrust: list[float], angle: list[float], dt: float
) -> None:
    p = params(
        **{
            "gnss_dropout.start": 0.0,
            "gnss_dropout.duration": 0.2,
            "jet_fail_time.A": 0.1,
            "waves.first_order": True,
        }
    )
    model = PlantModel.from_params(p)
    positions, B, fail = model.positions.copy(), model.B.copy(), model.fail_time.copy()
    rng = np.random.default_rng(5)
    state = initial_state(model, 0.0, rng)
    state = step(model, state, np.zeros(3), np.zeros(3), 0.05, rng)  # held_xy is set now
    assert state.held_xy is not None
    cmd_j, cmd_a = np.array(thrust), np.array(angle)
    cmd_j0, cmd_a0 = cmd_j.copy(), cmd_a.copy()
    snap = _snapshot(state)
    new = step(model, state, cmd_j, cmd_a, state.t + dt, rng)
    _assert_same(state, snap)
    np.testing.assert_array_equal(cmd_j, cmd_j0)
    np.testing.assert_array_equal(cmd_a, cmd_a0)
    assert new.x is not state.x
    snap_new = _snapshot(new)
    out = outputs(model, new)
    _assert_same(new, snap_new)
    # Outputs are copies: writing into them cannot reach the state.
    for name in (
        "pose",
        "velocity",
        "pose_meas",
        "velocity_meas",
        "jet_thrust",
        "jet_angle",
        "tau_c",
        "tau_env",
        "energy",
    ):
        getattr(out, name)[...] = 12345.0
    _assert_same(new, snap_new)
    np.testing.assert_array_equal(model.positions, positions)
    np.testing.assert_array_equal(model.B, B)
    np.testing.assert_array_equal(model.fail_time, fail)


@settings(max_examples=50, deadline=None)
@given(thrust=vec3, angle=vec3, nu=vec3, current=st.lists(st.floats(-2, 2), min_size=2, max_size=2))
def test_pure_functions_do_not_mutate_their_inputs(
    thrust: list[float], angle: list[float], nu: list[float], current: list[float]
) -> None:
    J_, phi, nu_, cur = (np.array(a) for a in (thrust, angle, nu, current))
    pos = column_positions(27.64, 13.82, 17.5)
    B = control_matrix(27.64, 13.82, 17.5)
    arrays = [J_, phi, nu_, cur, pos, B]
    before = [a.copy() for a in arrays]
    tau_from_jets(B, J_, phi)
    jet_forces(J_, phi)
    morison_drag(11_316.0, pos, nu_, cur)
    coriolis(765_000.0, nu_)
    mass_diagonal(425_000.0, 113_333.0, 1.49e8, pos)
    thrust_rate(J_, phi, 20_000.0, 1.0)
    angle_rate(phi, J_, 1.25, 0.84)
    wrap_array(phi)
    harris_spectrum(np.abs(J_), 7.0, 0.0026, 1800.0)
    for a, b in zip(arrays, before, strict=True):
        np.testing.assert_array_equal(a, b)
    gusts = GustField.draw(7.0, 0.0026, 1800.0, 0.002, 0.5, 8, np.random.default_rng(0))
    g_before = [gusts.omega.copy(), gusts.amplitude.copy(), gusts.phase.copy()]
    gusts(3.0)
    gusts.std()
    for a, b in zip((gusts.omega, gusts.amplitude, gusts.phase), g_before, strict=True):
        np.testing.assert_array_equal(a, b)
    wind_load(7.0, 0.5, 0.1, nu_[0], nu_[1], 1.224, 1.0, 164.0, 0.05, 45.0)
    gauss_markov_step(0.3, 0.3, 0.05, 300.0, 0.1, np.random.default_rng(0))


def test_parameter_helpers_do_not_mutate_their_inputs() -> None:
    p = PlantParams()
    flat = flatten(p)
    values = {"mass": 1e6, "wind.speed": 3.0}
    values_before = dict(values)
    q = from_flat(PlantParams, values)
    assert values == values_before
    r = p.replace(**{"noise.position": 2.0})
    assert flatten(p) == flat  # the original is untouched
    assert r.noise.position == 2.0
    assert q.mass == 1e6


# ---------------------------------------------------------------- reproducibility


def _schedule(k: int, t: float) -> tuple[list[float], list[float]]:
    """A command changing every 0.6 s: a common time of the 0.1, 0.05, 0.03 and 0.02 s grids."""
    i = math.floor(t / 0.6 + 1e-9)
    j = 5_000.0 + 4_000.0 * math.sin(0.7 * i)
    return [j, 0.8 * j, 1.2 * j], [0.3, -2.0, 3.0 + 0.2 * i]


def _all_outputs(run: Run) -> list[np.ndarray]:
    names = (
        "pose",
        "velocity",
        "pose_meas",
        "velocity_meas",
        "gnss_ok",
        "jet_thrust",
        "jet_angle",
        "jet_ok",
        "tau_c",
        "tau_env",
        "energy",
    )
    return [run.series(n) for n in names]


def test_same_seed_same_run_bit_for_bit_other_seed_differs() -> None:
    p = params(
        **{
            "gnss_dropout.start": 3.0,
            "gnss_dropout.duration": 1.0,
            "jet_fail_time.C": 4.0,
            "waves.first_order": True,
        }
    )
    a = simulate(p, _schedule, duration=8.0, dt=0.1)
    b = simulate(p, _schedule, duration=8.0, dt=0.1)
    for x, y in zip(_all_outputs(a), _all_outputs(b), strict=True):
        assert np.array_equal(x, y)
    c = simulate(p.replace(seed=2), _schedule, duration=8.0, dt=0.1)
    assert not np.array_equal(a.series("pose_meas"), c.series("pose_meas"))
    assert not np.array_equal(a.series("tau_env"), c.series("tau_env"))
    assert not np.array_equal(a.states[0].gusts.phase, c.states[0].gusts.phase)


@pytest.mark.parametrize("dt_fine", [0.05, 0.02, 0.03])
def test_draws_do_not_depend_on_the_communication_step(dt_fine: float) -> None:
    # The default plant (gusts, current, drift, noise) under a changing command, stepped at
    # 0.1 s and at a finer step; compared at the common times (every 0.3 s covers all three).
    p = params()
    T = 9.0
    coarse = simulate(p, _schedule, duration=T, dt=0.1)
    fine = simulate(p, _schedule, duration=T, dt=dt_fine)
    common = np.arange(0.0, T + 1e-9, 0.3)
    ic = np.round(common / 0.1).astype(int)
    i_f = np.round(common / dt_fine).astype(int)
    for i, j in zip(ic, i_f, strict=True):
        sc, sf = coarse.states[i], fine.states[j]
        assert sc.t == pytest.approx(sf.t, abs=1e-9)
        # The random draws are the same numbers, bit for bit, whatever the step.
        assert np.array_equal(sc.noise, sf.noise)
        assert sc.current_speed == sf.current_speed
        assert sc.drift_force == sf.drift_force
        assert (sc.k_env, sc.k_sensor) == (sf.k_env, sf.k_sensor)
        oc, of = coarse.outs[i], fine.outs[j]
        # The trajectories differ only by RK4 on different sub-steps (0.05 s against 0.02 or
        # 0.03 s). The angle rate limit puts a kink in the jets' right-hand side, where RK4 is
        # only O(h²) locally: measured up to 3.2e-5 rad of jet angle, 1.9e-4 N of thrust (the
        # smooth lag's O(h⁴) error), 1.1e-6 m of position, 2e-7 m/s of velocity. Bounds ×10.
        np.testing.assert_allclose(oc.pose, of.pose, rtol=0.0, atol=1e-5)
        np.testing.assert_allclose(oc.velocity, of.velocity, rtol=0.0, atol=2e-6)
        np.testing.assert_allclose(oc.pose_meas, of.pose_meas, rtol=0.0, atol=1e-5)
        np.testing.assert_allclose(oc.jet_thrust, of.jet_thrust, rtol=0.0, atol=2e-3)
        np.testing.assert_allclose(oc.jet_angle, of.jet_angle, rtol=0.0, atol=3e-4)
        if dt_fine == 0.05:
            # Same RK4 sub-steps (0.05 s) on both grids: identical up to the round-off of the
            # sub-step times (measured 6e-17 m/s, 1.8e-12 N, 7e-15 rad); 1e-12 m, 1e-9 N.
            np.testing.assert_allclose(oc.pose, of.pose, rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(oc.jet_thrust, of.jet_thrust, rtol=0.0, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(angles=st.lists(moderate, min_size=1, max_size=20))
@example(angles=[math.pi, -math.pi, 3 * math.pi, math.nextafter(math.pi, 4.0), 0.0, -0.0])
def test_wrap1_is_wrap_array_bit_for_bit(angles: list[float]) -> None:
    # The plant wraps its jet angles on Python floats (issue #9): exactly as wrap_array.
    assert [wrap1(a) for a in angles] == wrap_array(np.array(angles)).tolist()


@settings(max_examples=200, deadline=None)
@given(
    nu=st.tuples(*[st.floats(-10.0, 10.0)] * 3),
    current=st.tuples(*[st.floats(-2.0, 2.0)] * 2),
)
def test_drag_jacobian_rows_equal_finite_differences(
    nu: tuple[float, float, float], current: tuple[float, float]
) -> None:
    positions = column_positions(9.0, 5.0, 8.7)
    u, v, r = nu
    speeds = [math.hypot(u - r * y - current[0], v + r * x - current[1]) for x, y in positions]
    assume(min(speeds) > 0.01)  # |v|v is C¹ but not C² at rest: central differences err O(h) there
    jac = np.array(drag_jacobian_rows(300.0, positions.tolist(), *nu, *current))
    h = 1e-6
    for k in range(3):
        up, down = np.array(nu, dtype=float), np.array(nu, dtype=float)
        up[k] += h
        down[k] -= h
        numeric = (
            morison_drag(300.0, positions, up, current)
            - morison_drag(300.0, positions, down, current)
        ) / (2 * h)
        np.testing.assert_allclose(
            jac[:, k], numeric, rtol=1e-4, atol=1e-3 * (1 + np.abs(numeric).max())
        )
