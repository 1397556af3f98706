"""The allocator's numerics (``fmus.numerics.allocation``): analytic checks and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fmus.numerics import allocation as al
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.geometry import jet_forces

EPS = np.finfo(float).eps
MODEL = al.AllocatorModel.from_params(al.AllocatorParams())
B = MODEL.B
PATTERNS = [tuple(bool(m >> i & 1) for i in range(3)) for m in range(8)]
REACHING = [p for p in PATTERNS if sum(p) >= 2]  # all jets, and every single-jet loss
D_INIT_PAPER = math.hypot(20.0, 20.0)  # the paper's start (−20, −20) to the target (0, 0)
RNG_TAUS = np.random.default_rng(4).normal(size=(50, 3)) * (8e3, 8e3, 2e5)


def _model(**flat: object) -> al.AllocatorModel:
    return al.AllocatorModel.from_params(al.AllocatorParams().replace(**flat))


def _run(
    model: al.AllocatorModel, *inputs: al.AllocatorInputs
) -> tuple[al.AllocatorState, list[al.AllocatorOutputs]]:
    """Initialize on the first inputs (not latching), then one latching step per input."""
    state = al.initial_state(model, inputs[0].jet_angle)
    state, out = al.step(model, state, inputs[0], latch=False)
    outs = [out]
    for item in inputs:
        state, out = al.step(model, state, item)
        outs.append(out)
    return state, outs


def _columns(pattern: tuple[bool, ...]) -> np.ndarray:
    return np.repeat(np.array(pattern), 2)


def _residual_bound(pattern: tuple[bool, ...], tau: np.ndarray) -> float:
    """Round-off bound of ‖B_a·f − τ‖ for a backward-stable solve: a few ulp times cond(B_a)."""
    return 16 * EPS * float(np.linalg.cond(B[:, _columns(pattern)])) * float(np.linalg.norm(tau))


# ---------------------------------------------------------------- allocation (2b), (3)


@pytest.mark.parametrize("pattern", REACHING, ids=str)
def test_unsaturated_allocation_reproduces_tau(pattern: tuple[bool, ...]) -> None:
    model = _model(min_thrust_for_angle=0.0, thrust_max=1e6)  # the unsaturated allocation
    P = model.inverse(np.array(pattern))
    for tau in RNG_TAUS:
        f = al.allocate_forces(P, tau)
        assert np.all(f[~_columns(pattern)] == 0.0)  # a lost jet is given nothing
        assert np.linalg.norm(B @ f - tau) <= _residual_bound(pattern, tau)
        _, (_, out) = _run(model, al.AllocatorInputs.of(tau, jet_ok=pattern))
        assert max(out.thrust_cmd) < 1e6  # nothing saturates: the claim is exact
        assert np.linalg.norm(out.tau_alloc - tau) <= _residual_bound(pattern, tau)
        assert np.all(out.thrust_cmd[~np.array(pattern)] == 0.0)


@pytest.mark.parametrize("pattern", PATTERNS[1:], ids=str)
def test_allocation_is_the_minimum_norm_least_squares_solution(pattern: tuple[bool, ...]) -> None:
    cols = _columns(pattern)
    for tau in RNG_TAUS:
        f = al.allocate_forces(MODEL.inverse(np.array(pattern)), tau)
        expected = np.zeros(6)
        expected[cols] = np.linalg.lstsq(B[:, cols], tau, rcond=None)[0]
        np.testing.assert_allclose(f, expected, rtol=0, atol=1e-13 * np.linalg.norm(tau))


def test_one_jet_gives_the_least_squares_best_and_exactly_what_it_can() -> None:
    only_a = np.array([True, False, False])
    P = MODEL.inverse(only_a)
    # Jet A alone at (d_AG, 0): N_z = d_AG·F_y is what it can give, and it gives it exactly.
    reachable = np.array([1_000.0, 2_000.0, 27.64 * 2_000.0])
    np.testing.assert_allclose(B @ al.allocate_forces(P, reachable), reachable, rtol=1e-14)
    tau = np.array([3_000.0, -1_000.0, 50_000.0])
    f = al.allocate_forces(P, tau)
    Ba = B[:, _columns((True, False, False))]
    # Normal equations: the residual is orthogonal to what the jet can give; and it is not 0.
    np.testing.assert_allclose(Ba.T @ (B @ f - tau), 0.0, atol=1e-9)
    assert np.linalg.norm(B @ f - tau) > 1_000.0
    assert np.all(al.allocate_forces(MODEL.inverse(np.zeros(3, bool)), tau) == 0.0)


def test_thrust_and_angle_extraction_inverts_the_jet_forces() -> None:
    thrust = np.array([12_000.0, 0.5, 20_000.0])
    angle = np.array([2.9, -1.2, -math.pi])
    J, phi = al.thrusts_and_angles(jet_forces(thrust, angle))
    np.testing.assert_allclose(J, thrust, rtol=1e-15)
    np.testing.assert_allclose(phi, [2.9, -1.2, math.pi], rtol=1e-15)  # −π is reported as π
    # atan2(−0, −1) = −π: the wrap still answers π.
    assert al.thrusts_and_angles(np.array([-0.0, -1.0, 0, 0, 0, 0]))[1][0] == math.pi


# ---------------------------------------------------------------- angles and faults


def test_a_weak_or_lost_jet_keeps_its_last_angle_command() -> None:
    model = _model()
    strong = al.AllocatorInputs.of((10_000.0, 4_000.0, 0.0))
    state, (_, first) = _run(model, strong)
    assert np.all(first.thrust_cmd > 50.0)
    for weak_tau, ok in (
        ((30.0, 0.0, 0.0), (True, True, True)),
        ((8e3, 0, 0), (True, False, True)),
    ):
        _, out = al.step(model, state, al.AllocatorInputs.of(weak_tau, jet_ok=ok))
        held = (out.thrust_cmd < 50.0) | ~np.array(ok)
        assert held.any()
        np.testing.assert_array_equal(out.angle_cmd[held], first.angle_cmd[held])
        assert np.all(out.thrust_cmd[~np.array(ok)] == 0.0)


def test_before_any_command_an_idle_jet_holds_its_actual_angle() -> None:
    inputs = al.AllocatorInputs.of((0.0, 0.0, 0.0), jet_angle=(0.3, 7.0, -math.pi))
    _, (init, out) = _run(_model(), inputs)
    expected = [0.3, 7.0 - 2 * math.pi, math.pi]
    np.testing.assert_allclose(init.angle_cmd, expected, rtol=1e-15)
    np.testing.assert_allclose(out.angle_cmd, expected, rtol=1e-15)
    assert np.all(out.thrust_cmd == 0.0)


def test_unreachable_warning_is_given_once_per_loss() -> None:
    model = _model()
    tau = (5_000.0, 1_000.0, 1e5)
    single = al.AllocatorInputs.of(tau, jet_ok=(False, True, False))
    two = al.AllocatorInputs.of(tau, jet_ok=(False, True, True))
    none = al.AllocatorInputs.of(tau, jet_ok=(False, False, False))
    _, outs = _run(model, two, single, single, single, two, none, none)
    warnings = [o.warning for o in outs]
    assert warnings[:2] == [None, None]
    assert warnings[2] is not None
    assert "only 1 jet(s)" in warnings[2]
    assert "jets left: B" in warnings[2]
    assert warnings[3:6] == [None, None, None]
    assert warnings[6] is not None
    assert "jets left: none" in warnings[6]
    assert warnings[7] is None
    assert np.all(outs[-1].thrust_cmd == 0.0)
    np.testing.assert_array_equal(outs[-1].tau_alloc, 0.0)


# ---------------------------------------------------------------- TUL (section IV)


def test_tul_paper_values() -> None:
    inside = 3.0  # any d < r
    p_a = al.tul_factor(inside, D_INIT_PAPER, 5.0, al.TUL_A_CASE_A)
    p_b = al.tul_factor(inside, D_INIT_PAPER, 5.0, al.TUL_A_CASE_B)
    p_b_printed = al.tul_factor(inside, D_INIT_PAPER, 5.0, al.TUL_A_CASE_B_PRINTED)
    assert round(p_a, 3) == 0.850
    assert round(p_b, 2) == 0.40
    assert round(p_b_printed, 2) == 0.60
    assert al.AllocatorParams().tul.a == al.TUL_A_CASE_A  # the default is the paper's case A


def test_tul_is_one_from_d_init_out_and_continuous_at_both_edges() -> None:
    a, r, d0 = 143.72, 5.0, D_INIT_PAPER
    assert al.tul_factor(d0, d0, r, a) == 1.0
    assert al.tul_factor(1e6, d0, r, a) == 1.0
    for edge in (r, d0):
        below = al.tul_factor(math.nextafter(edge, 0.0), d0, r, a)
        above = al.tul_factor(math.nextafter(edge, math.inf), d0, r, a)
        assert abs(above - below) <= 4 * EPS
    assert al.tul_factor(0.0, d0, r, a) == al.tul_factor(r, d0, r, a)  # flat inside
    assert al.tul_factor(2.0, 4.0, r, a) == 1.0  # a start inside the circle: never above 1


@settings(max_examples=300, deadline=None)
@given(
    d1=st.floats(0.0, 1e4),
    d2=st.floats(0.0, 1e4),
    d_init=st.floats(0.0, 1e4),
    radius=st.floats(1e-3, 1e3),
    a=st.floats(1e-2, 1e4),
)
def test_tul_factor_is_lipschitz_monotone_and_in_range(
    d1: float, d2: float, d_init: float, radius: float, a: float
) -> None:
    p1 = al.tul_factor(d1, d_init, radius, a)
    p2 = al.tul_factor(d2, d_init, radius, a)
    assert 0.0 <= p1 <= 1.0
    assert abs(p1 - p2) <= abs(d1 - d2) / a + 4 * EPS  # |dp/dd| = p/a ≤ 1/a: continuous in d
    if d1 <= d2:
        assert p1 <= p2


def test_step_latches_d_init_at_the_first_step_and_clips_each_jet() -> None:
    model = _model(**{"tul.enabled": True})
    big = (40_000.0, 10_000.0, 5e5)
    start = al.AllocatorInputs.of(big, pose=(-20.0, -20.0))
    inside = al.AllocatorInputs.of(big, pose=(1.0, 2.0))
    state = al.initial_state(model, start.jet_angle)
    state, init = al.step(model, state, start, latch=False)
    assert state.d_init is None  # not latched at initialization
    assert init.p == 1.0
    state, first = al.step(model, state, start)
    assert state.d_init == pytest.approx(D_INIT_PAPER, rel=1e-15)
    assert first.p == 1.0
    assert first.distance == pytest.approx(D_INIT_PAPER, rel=1e-15)
    state, out = al.step(model, state, inside)
    assert round(out.p, 3) == 0.850
    assert out.limit == pytest.approx(out.p * 20_000.0, rel=1e-15)
    unclipped = al.thrusts_and_angles(al.allocate_forces(model.inverse(np.ones(3, bool)), big))[0]
    np.testing.assert_array_equal(out.thrust_cmd, np.minimum(unclipped, out.limit))
    assert 0 < (unclipped > out.limit).sum() < 3  # jet by jet: some clipped, some as allocated
    # A given d_init is used from the start.
    given_model = _model(**{"tul.enabled": True, "tul.d_init": 10.0})
    _, (g_init, _, g_inside) = _run(given_model, start, inside)
    assert g_init.p == 1.0
    assert g_inside.p == pytest.approx(math.exp((5.0 - 10.0) / 143.72), rel=1e-15)
    # TUL off: p = 1 and the limit is thrust_max wherever the platform is.
    _, (_, _, off) = _run(_model(), start, inside)
    assert (off.p, off.limit) == (1.0, 20_000.0)


# ---------------------------------------------------------------- options beyond the paper


def _angle_between(u: np.ndarray, v: np.ndarray) -> float:
    return math.acos(min(1.0, float(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))))


@pytest.mark.parametrize("pattern", REACHING, ids=str)
def test_direction_preserving_saturation_keeps_tau_parallel(pattern: tuple[bool, ...]) -> None:
    tau = np.array([90_000.0, -40_000.0, 6e5])
    inputs = al.AllocatorInputs.of(tau, jet_ok=pattern)
    _, (_, scaled) = _run(_model(saturation=al.SATURATION_SCALE), inputs)
    _, (_, clipped) = _run(_model(saturation=al.SATURATION_CLIP), inputs)
    assert max(scaled.thrust_cmd) == pytest.approx(20_000.0, rel=1e-15)  # it binds
    s = float(scaled.tau_alloc @ tau / (tau @ tau))
    assert 0.0 < s < 1.0
    np.testing.assert_allclose(scaled.tau_alloc, s * tau, rtol=0, atol=1e-12 * np.linalg.norm(tau))
    assert _angle_between(clipped.tau_alloc, tau) > 1e-3  # clipping jet by jet turns τ


def test_parasitic_reduction_scales_by_the_cosine_of_the_turn_left() -> None:
    tau = np.array([20_000.0, 5_000.0, 1e5])
    _, (_, plain) = _run(_model(), al.AllocatorInputs.of(tau))
    actual = plain.angle_cmd + np.array([0.0, math.pi / 3, math.pi * 0.75])
    _, (_, reduced) = _run(
        _model(parasitic_reduction=True), al.AllocatorInputs.of(tau, jet_angle=actual)
    )
    np.testing.assert_array_equal(reduced.angle_cmd, plain.angle_cmd)  # angles are unchanged
    np.testing.assert_allclose(
        reduced.thrust_cmd, plain.thrust_cmd * [1.0, 0.5, 0.0], rtol=1e-12, atol=1e-9
    )


# ---------------------------------------------------------------- bad parameters and inputs


def test_bad_parameters_are_refused_naming_each() -> None:
    with pytest.raises(ParameterError) as info:
        al.AllocatorParams().replace(
            **{
                "tul.a": 0.0,
                "tul.radius": -5.0,
                "thrust_max": 0.0,
                "d_AG": math.nan,
                "tul.d_init": math.inf,
                "saturation": 2,
            }
        )
    assert {p.name for p in info.value.problems} == {
        "tul.a",
        "tul.radius",
        "thrust_max",
        "d_AG",
        "tul.d_init",
        "saturation",
    }
    assert "tul.a = 0.0: must be a finite number > 0" in str(info.value)


@pytest.mark.parametrize(
    ("geometry", "jets"),
    [
        ({"d_DC": 0.0}, "B+C"),  # B and C at one point: losing A leaves τ unreachable
        ({"d_DC": 1e-15}, "B+C"),  # numerically the same
        ({"d_AG": 0.0, "d_DG": 0.0, "d_DC": 0.0}, "A+B; A+C; B+C; A+B+C"),
    ],
)
def test_rank_deficient_geometry_is_refused_naming_it(geometry: dict, jets: str) -> None:
    with pytest.raises(ParameterError) as info:
        al.AllocatorParams().replace(**geometry)
    (problem,) = info.value.problems
    assert problem.name == "d_AG, d_DG, d_DC"
    assert f"rank-deficient for jets {jets}:" in problem.allowed
    # Degenerate-looking but sound: collinear jets (G at A, D at G) still span every τ.
    al.AllocatorParams(d_AG=0.0, d_DG=0.0)


@pytest.mark.parametrize(
    ("field", "index", "name"),
    [
        ("tau_cmd", 0, "tau_cmd.Fx"),
        ("tau_cmd", 2, "tau_cmd.Nz"),
        ("pose", 1, "pose_meas.y"),
        ("reference", 0, "reference.x"),
        ("jet_angle", 2, "jet_angle.C"),
    ],
)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused_naming_it(
    field: str, index: int, name: str, bad: float
) -> None:
    state = al.initial_state(MODEL, np.zeros(3))
    good = al.AllocatorInputs.of((1e3, 2e3, 3e3))
    values = getattr(good, field).copy()
    values[index] = bad
    inputs = al.AllocatorInputs(**{**good.__dict__, field: values})
    with pytest.raises(InputError) as info:
        al.step(MODEL, state, inputs)
    assert [p.name for p in info.value.problems] == [name]
    assert f"{name} = {bad}: must be finite" in str(info.value)


def test_a_distance_beyond_the_float_range_is_refused() -> None:
    state = al.initial_state(MODEL, np.zeros(3))
    inputs = al.AllocatorInputs.of((0.0, 0.0, 0.0), pose=(1e308, 0.0), reference=(-1e308, 0.0))
    with pytest.raises(InputError, match="distance must be finite"):
        al.step(MODEL, state, inputs)


# ---------------------------------------------------------------- invariants (hypothesis)

finite = st.floats(allow_nan=False, allow_infinity=False)
position = st.floats(-1e6, 1e6)
booleans3 = st.tuples(st.booleans(), st.booleans(), st.booleans())
MODELS = {
    (tul, sat, par): _model(
        **{"tul.enabled": tul, "saturation": sat, "parasitic_reduction": par, "tul.a": 25.41}
    )
    for tul in (False, True)
    for sat in (0, 1)
    for par in (False, True)
}


def _frozen(values: tuple[float, ...] | tuple[bool, ...], dtype: type) -> np.ndarray:
    arr = np.array(values, dtype=dtype)
    arr.flags.writeable = False  # an in-place change anywhere would raise
    return arr


@settings(max_examples=400, deadline=None)
@given(
    tau=st.tuples(finite, finite, finite),
    ok=booleans3,
    pose=st.tuples(position, position),
    reference=st.tuples(position, position),
    jet_angle=st.tuples(finite, finite, finite),
    last_angle=st.tuples(finite, finite, finite),
    options=st.sampled_from(sorted(MODELS)),
    d_init=st.none() | st.floats(0.0, 1e4),
)
@example(
    tau=(1.7976931348623157e308, -1.7976931348623157e308, 1.7976931348623157e308),
    ok=(True, True, True),
    pose=(0.0, 0.0),
    reference=(0.0, 0.0),
    jet_angle=(math.nextafter(math.pi, 4.0), 0.0, 0.0),
    last_angle=(0.0, 0.0, 0.0),
    options=(True, 1, True),
    d_init=None,
)
@example(
    tau=(5e-324, 0.0, -5e-324),
    ok=(False, True, False),
    pose=(3.0, 0.0),
    reference=(0.0, 0.0),
    jet_angle=(0.0, 0.0, 0.0),
    last_angle=(-math.pi, 0.0, 0.0),
    options=(True, 0, False),
    d_init=40.0,
)
def test_any_finite_input_gives_bounded_finite_commands_and_mutates_nothing(
    tau: tuple[float, float, float],
    ok: tuple[bool, bool, bool],
    pose: tuple[float, float],
    reference: tuple[float, float],
    jet_angle: tuple[float, float, float],
    last_angle: tuple[float, float, float],
    options: tuple[bool, int, bool],
    d_init: float | None,
) -> None:
    model = MODELS[options]
    inputs = al.AllocatorInputs(
        tau_cmd=_frozen(tau, float),
        pose=_frozen(pose, float),
        reference=_frozen(reference, float),
        jet_ok=_frozen(ok, bool),
        jet_angle=_frozen(jet_angle, float),
    )
    state = al.AllocatorState(d_init=d_init, angle_cmd=_frozen(last_angle, float), warned=False)
    new_state, out = al.step(model, state, inputs)
    assert 0.0 < out.p <= 1.0
    assert out.limit == out.p * 20_000.0
    assert np.all((out.thrust_cmd >= 0.0) & (out.thrust_cmd <= out.limit))
    assert np.all(out.thrust_cmd[~np.array(ok)] == 0.0)
    assert np.all((out.angle_cmd > -math.pi) & (out.angle_cmd <= math.pi))
    values = [*out.thrust_cmd, *out.angle_cmd, out.p, out.limit, out.distance, *out.tau_alloc]
    assert all(math.isfinite(v) for v in values)
    assert (out.warning is not None) == (sum(ok) < 2)
    assert new_state.d_init == (out.distance if d_init is None else d_init)
    # Nothing was changed in place (the arrays are read-only), and the old state is intact.
    assert state.angle_cmd.tolist() == list(last_angle)
    assert inputs.tau_cmd.tolist() == list(tau)


@settings(max_examples=300, deadline=None)
@given(
    tau=st.tuples(*[st.floats(-1e150, 1e150, allow_subnormal=False)] * 3),
    pattern=st.sampled_from(REACHING),
)
def test_any_tau_is_reproduced_by_two_or_three_jets(
    tau: tuple[float, float, float], pattern: tuple[bool, ...]
) -> None:
    t = np.array(tau)
    f = al.allocate_forces(MODEL.inverse(np.array(pattern)), t)
    # Relative round-off, plus an absolute floor where f falls to subnormal numbers (τ < 1e-300).
    assert np.linalg.norm(B @ f - t) <= _residual_bound(pattern, t) + 1e-300


# ---------------------------------------------------------------- the step against the array form


@settings(max_examples=300, deadline=None)
@given(
    tau=st.tuples(*[st.floats(-1e6, 1e6)] * 3),
    pattern=st.sampled_from(PATTERNS),
    saturation=st.sampled_from([al.SATURATION_CLIP, al.SATURATION_SCALE]),
    parasitic=st.booleans(),
    jet_angle=st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
)
def test_step_on_floats_equals_the_array_functions(
    tau: tuple[float, float, float],
    pattern: tuple[bool, ...],
    saturation: int,
    parasitic: bool,
    jet_angle: tuple[float, float, float],
) -> None:
    # step() runs on Python floats for speed (issue #9); the public array functions are the
    # reference it must agree with to round-off: B_a⁺τ, then (3), then the saturation.
    model = _model(saturation=saturation, parasitic_reduction=parasitic)
    ok = np.array(pattern)
    inputs = al.AllocatorInputs.of(tau, (30.0, -4.0), (0.0, 0.0), pattern, jet_angle)
    state = al.initial_state(model, np.array(jet_angle))
    _, out = al.step(model, state, inputs)

    thrust, angle = al.thrusts_and_angles(al.allocate_forces(model.inverse(ok), np.array(tau)))
    keep = ~ok | (thrust < model.params.min_thrust_for_angle)
    angle_cmd = np.where(keep, state.angle_cmd, angle)
    expected = al.saturate(np.where(ok, thrust, 0.0), out.limit, saturation)
    if parasitic:
        expected = expected * al.parasitic_factor(angle_cmd, np.array(jet_angle))
    np.testing.assert_allclose(out.thrust_cmd, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out.angle_cmd, angle_cmd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        out.tau_alloc, B @ jet_forces(out.thrust_cmd, out.angle_cmd), rtol=1e-12, atol=1e-9
    )
