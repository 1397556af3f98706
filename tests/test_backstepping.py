"""The backstepping law and the controller sample: derivatives, stability, robustness, inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmus.numerics import backstepping as bs
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.kinematics import rotation
from fmus.numerics.parameters import from_flat

from .numerics.numerics_support import SHIP

START_ETA = np.array([-20.0, -20.0, math.radians(-20.0)])
START_NU = np.array([0.1, -0.1, -0.01])
ZERO3 = np.zeros(3)
# Gains of the scale the spec names for a platform of this mass (scenarios.md, "tuned gains").
TUNED = {
    "gains_a.lambda_p": 0.005,
    "gains_a.k": 0.05,
    "gains_a.k1": 0.05,
    "gains_a.c_u": 0.2,
    "gains_a.c_v": 0.2,
    "gains_a.lambda_psi": 0.01,
    "gains_a.c_psi": 0.1,
    "gains_a.c_r": 0.5,
    "gains_a.c_Fx": 0.5,
    "gains_a.c_Fy": 0.5,
    "gains_a.c_Nz": 0.5,
}


VESSELS = {"platform": {}, "ship": SHIP, "ship with drag": {**SHIP, "drag": 9000.0}}


def _model(**flat: object) -> bs.ControllerModel:
    return bs.ControllerModel.from_params(from_flat(bs.ControllerParams, flat))


def _rk4(f, x, h):  # type: ignore[no-untyped-def]
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# ------------------------------------------------------------------ analytic derivatives


@pytest.mark.parametrize("vessel", list(VESSELS))
@pytest.mark.parametrize("variant", [1, 2])
@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("with_bias", [False, True])
def test_analytic_derivatives_match_finite_differences(
    vessel: str, variant: int, moving: bool, with_bias: bool
) -> None:
    """Along a smooth, noise-free trajectory of the model itself, τ̇_des and ζ̇ are exact."""
    model = _model(variant=variant, **VESSELS[vessel])
    nu_r = np.array([0.3, -0.2, 0.004]) if moving else ZERO3
    bias_i = np.array([3000.0, -2000.0, 40_000.0]) if with_bias else None

    def tau_c(t: float) -> np.ndarray:
        return np.array(
            [20e3 * math.sin(0.3 * t), 15e3 * math.cos(0.2 * t), 4e5 * math.sin(0.1 * t)]
        )

    def bias_b(psi: float) -> np.ndarray | None:
        if bias_i is None:
            return None
        return np.array([*(rotation(psi).T @ bias_i[:2]), bias_i[2]])

    def f(s: np.ndarray) -> np.ndarray:
        """State (η, ν, η_R, t): the model driven by τ_c(t), the reference moving with ν_R."""
        eta, nu, eta_r, t = s[:3], s[3:6], s[6:9], s[9]
        load = model.hydro(nu) + tau_c(t)
        b = bias_b(eta[2])
        if b is not None:
            load = load + b
        ds = np.empty(10)
        ds[:2] = rotation(eta[2]) @ nu[:2]
        ds[2] = nu[2]
        ds[3:6] = load / model.mass
        ds[6:8] = rotation(eta_r[2]) @ nu_r[:2]
        ds[8] = nu_r[2]
        ds[9] = 1.0
        return ds

    def terms(s: np.ndarray) -> bs.LawTerms:
        return bs.law(model, s[:3], s[3:6], tau_c(s[9]), s[6:9], nu_r, bias_b(s[2]))

    s = np.concatenate([START_ETA, START_NU, [1.0, 2.0, 0.1], [0.0]])
    h = 1e-3
    for _ in range(2000):  # 2 s along the trajectory, then differentiate there
        s = _rk4(f, s, h)
    here = terms(s)
    fwd, bwd = terms(_rk4(f, s, h)), terms(_rk4(f, s, -h))
    fd_tau = (fwd.tau_des - bwd.tau_des) / (2 * h)
    fd_zeta = (fwd.zeta - bwd.zeta) / (2 * h)
    # Central differences are O(h²): h = 1 ms leaves ~1e-6 of the signal; 1e-5 relative is margin.
    np.testing.assert_allclose(here.tau_des_dot, fd_tau, rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(here.zeta_dot, fd_zeta, rtol=1e-5, atol=1e-12)


# ------------------------------------------------------------------ stability


def _exact_loop(
    model: bs.ControllerModel,
    duration: float,
    dt: float,
    load_i: np.ndarray | None = None,
    eta0: np.ndarray = START_ETA,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed loop in which τ_c obeys (7a) or (7b) exactly and the plant is the model.

    The controller samples every ``dt`` (τ_cmd held in between); the plant is integrated with
    RK4 at dt/4. ``load_i`` is a constant unmodelled load (F_x, F_y in {I}, N_z).
    Returns (times, V_f, errors).
    """
    p = model.params
    case_a = p.variant == 1
    tau_time = p.gains_a.tau1 if case_a else p.gains_b.tau2
    state = bs.controller_init()
    s = np.concatenate([eta0, START_NU, ZERO3, ZERO3])  # η, ν, τ_c, p = τ̇_c
    lyap, errors = [], []

    def f(s: np.ndarray, tau_cmd: np.ndarray) -> np.ndarray:
        eta, nu, tau, rate = s[:3], s[3:6], s[6:9], s[9:12]
        load = model.hydro(nu) + tau
        if load_i is not None:
            load = load + np.array([*(rotation(eta[2]).T @ load_i[:2]), load_i[2]])
        ds = np.zeros(12)
        ds[:2] = rotation(eta[2]) @ nu[:2]
        ds[2] = nu[2]
        ds[3:6] = load / model.mass
        if case_a:
            ds[6:9] = (tau_cmd - tau) / tau_time
        else:
            ds[6:9] = rate
            ds[9:12] = (tau_cmd - rate - tau) / tau_time
        return ds

    n = round(duration / dt)
    for _ in range(n):
        inputs = bs.ControllerInputs(s[:3], s[3:6], s[6:9], ZERO3, ZERO3)
        state, out = bs.control_step(model, state, inputs, dt)
        lyap.append(out.lyapunov)
        errors.append(out.error)
        for _ in range(4):
            s = _rk4(lambda x, u=out.tau_cmd: f(x, u), s, dt / 4)
    return np.arange(n) * dt, np.array(lyap), np.array(errors)


@pytest.mark.parametrize("vessel", list(VESSELS))
def test_case_a_lyapunov_decreases_and_errors_converge(vessel: str) -> None:
    """On the controller's own model, for the platform and for a ship (m22 ≠ m11, damping)."""
    _, lyap, err = _exact_loop(_model(variant=1, **VESSELS[vessel]), duration=300.0, dt=0.02)
    # Sampling at 50 Hz against a 1.25 s force lag: V_f decreases at every sample (no tolerance).
    assert np.all(np.diff(lyap) < 0.0)
    assert lyap[-1] < 1e-9 * lyap[0]
    assert np.hypot(err[-1, 0], err[-1, 1]) < 0.01  # [m], from 28 m
    assert abs(err[-1, 2]) < math.radians(0.01)


def test_case_b_lyapunov_decreases_and_errors_converge() -> None:
    # Case B's law needs p = τ̇_c and τ̈_des; they come from filtered derivatives, whose lag
    # breaks the proof's exact cancellation. With T_d = 0.05 s and 100 Hz sampling the lag is
    # small enough that V_f still decreases at every sample; with T_d = 0.5 s it does not
    # (measured: V_f grows by a factor 3 once, at t ≈ 6.8 s, and still converges).
    _, lyap, err = _exact_loop(_model(variant=2, derivative_filter_time=0.05), 40.0, 0.01)
    assert np.all(np.diff(lyap) < 0.0)
    assert lyap[-1] < 1e-20 * lyap[0]
    assert np.hypot(err[-1, 0], err[-1, 1]) < 1e-6
    assert abs(err[-1, 2]) < 1e-6


def test_constant_unmodelled_load_bounded_and_removed_by_observer() -> None:
    load = np.array([2000.0, 2000.0, 20_000.0])  # ≈ 2.8 kN toward 45°, 20 kN·m: unmodelled
    # Tuned gains: position stiffness m̂11 (λ_p + c_u S) ≈ 19 kN/m, so the offset is visible.
    _, _, err = _exact_loop(_model(variant=1, **TUNED), 600.0, 0.05, load)
    offset = np.hypot(err[-2000:, 0], err[-2000:, 1])
    stiffness = 764_999.99 * (0.005 + 0.2 * 0.1)
    assert np.all(offset < 2.0 * np.hypot(*load[:2]) / stiffness)  # bounded (≈ 0.15 m)
    assert offset.mean() > 0.05  # and really there: without the observer it stays
    flat = {**TUNED, "variant": 1, "observer": 1, "bias_feedforward": True}
    _, _, err_obs = _exact_loop(_model(**flat), 600.0, 0.05, load)
    offset_obs = np.hypot(err_obs[-2000:, 0], err_obs[-2000:, 1])
    assert offset_obs.max() < 0.1 * offset.mean()  # the bias estimate removes the offset


# ------------------------------------------------------------------ heading across ±π


def test_heading_error_is_wrapped_and_turns_the_short_way() -> None:
    model = _model()
    at = bs.law(
        model,
        np.array([0, 0, math.radians(179)]),
        ZERO3,
        ZERO3,
        np.array([0, 0, math.radians(-179)]),
        ZERO3,
    )
    assert at.error[2] == pytest.approx(math.radians(-2.0), abs=1e-12)
    assert at.tau_des[2] > 0  # ψ increases through 180°: 2°, not 358°
    same = bs.law(
        model,
        np.array([0, 0, math.radians(-1)]),
        ZERO3,
        ZERO3,
        np.array([0, 0, math.radians(1)]),
        ZERO3,
    )
    np.testing.assert_allclose(at.tau_des, same.tau_des, rtol=1e-12)


# ------------------------------------------------------------------ properties

finite = st.floats(-1e3, 1e3, allow_nan=False)
speed = st.floats(-3.0, 3.0, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)
force = st.floats(-2e5, 2e5, allow_nan=False)
vec3 = st.tuples(finite, finite, angle).map(np.array)
vel3 = st.tuples(speed, speed, st.floats(-0.2, 0.2)).map(np.array)
load3 = st.tuples(force, force, st.floats(-5e6, 5e6)).map(np.array)


@settings(max_examples=60, deadline=None)
@given(
    eta=vec3,
    nu=vel3,
    tau=load3,
    eta_r=vec3,
    nu_r=vel3,
    variant=st.sampled_from([1, 2]),
    observer=st.sampled_from([0, 1]),
)
def test_outputs_finite_and_inputs_untouched(
    eta: np.ndarray,
    nu: np.ndarray,
    tau: np.ndarray,
    eta_r: np.ndarray,
    nu_r: np.ndarray,
    variant: int,
    observer: int,
) -> None:
    model = _model(variant=variant, observer=observer)
    copies = [a.copy() for a in (eta, nu, tau, eta_r, nu_r)]
    state = bs.controller_init()
    for _ in range(3):
        inputs = bs.ControllerInputs(eta, nu, tau, eta_r, nu_r)
        state, out = bs.control_step(model, state, inputs, 0.05)
        assert np.all(np.isfinite(out.tau_cmd))
        assert np.all(np.isfinite(out.estimate))
        assert math.isfinite(out.lyapunov)
        assert -math.pi < out.error[2] <= math.pi
    for a, c in zip((eta, nu, tau, eta_r, nu_r), copies, strict=True):
        np.testing.assert_array_equal(a, c)


@settings(max_examples=60, deadline=None)
@given(eta=vec3, nu=vel3, tau=load3, nu_r=vel3, alpha=angle, variant=st.sampled_from([1, 2]))
def test_law_is_equivariant_under_rotation_about_the_target(
    eta: np.ndarray,
    nu: np.ndarray,
    tau: np.ndarray,
    nu_r: np.ndarray,
    alpha: float,
    variant: int,
) -> None:
    """Rotating positions and headings about the target changes nothing in {B}."""
    model = _model(variant=variant)
    target = np.array([12.0, -7.0, 0.3])
    turned_eta = np.array(
        [*(target[:2] + rotation(alpha) @ (eta[:2] - target[:2])), eta[2] + alpha]
    )
    turned_target = np.array([*target[:2], target[2] + alpha])
    a = bs.law(model, eta, nu, tau, target, nu_r)
    b = bs.law(model, turned_eta, nu, tau, turned_target, nu_r)
    scale = np.array([1e5, 1e5, 1e7]) + np.abs(a.tau_des)
    np.testing.assert_allclose(a.tau_des / scale, b.tau_des / scale, atol=1e-9)
    np.testing.assert_allclose(a.tau_des_dot / scale, b.tau_des_dot / scale, atol=1e-9)
    assert a.lyapunov_pose == pytest.approx(b.lyapunov_pose, rel=1e-9, abs=1e-9)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("variant", 3),
        ("variant", 0),
        ("gains_a.k", 0.0),
        ("gains_b.c_px", -1.0),
        ("gains_a.tau1", 0.0),
        ("gains_b.tau2", -0.7),
        ("gains_a.lambda_p", 0.0),
        ("mass_error", -1.0),
        ("mass_error", math.nan),
        ("m11", 0.0),
        ("m33", -1.0),
        ("derivative_filter_time", 0.0),
        ("observer", 2),
        ("ekf.position_std", 0.0),
        ("gains_b.c_psi", math.inf),
    ],
)
def test_bad_parameters_are_refused_naming_them(name: str, value: float) -> None:
    with pytest.raises(ParameterError) as info:
        from_flat(bs.ControllerParams, {name: value})
    assert [p.name for p in info.value.problems] == [name]
    assert f"{name} = {value!r}" in str(info.value)


@pytest.mark.parametrize("field", ["pose_meas", "velocity_meas", "tau_c", "reference_pose"])
def test_non_finite_input_is_refused_and_state_kept(field: str) -> None:
    model = _model(variant=2, observer=1)
    state = bs.controller_init()
    good = bs.ControllerInputs(START_ETA, START_NU, ZERO3, ZERO3, ZERO3)
    state, _ = bs.control_step(model, state, good, 0.05)
    bad_value = START_ETA.copy() if field != "tau_c" else ZERO3.copy()
    bad_value[1] = math.nan
    bad = bs.ControllerInputs(**{**good.__dict__, field: bad_value})
    with pytest.raises(InputError) as info:
        bs.control_step(model, state, bad, 0.05)
    prefix = {"reference_pose": "reference", "tau_c": "tau_c"}.get(field, field)
    assert f"{prefix}." in str(info.value)
    again, _ = bs.control_step(model, state, good, 0.05)  # the state given is still usable
    assert again.observer is not None


@pytest.mark.parametrize("variant", [1, 2])
def test_inputs_that_overflow_the_law_are_refused_not_published_as_inf(variant: int) -> None:
    model = _model(variant=variant, observer=0)
    state, _ = bs.control_step(
        model,
        bs.controller_init(),
        bs.ControllerInputs(START_ETA, START_NU, ZERO3, ZERO3, ZERO3),
        0.05,
    )
    far = np.array([1e200, 0.0, 0.0])
    with pytest.raises(InputError, match=r"input out of range: reference\.x = 1e\+200: too large"):
        bs.control_step(
            model, state, bs.ControllerInputs(START_ETA, START_NU, ZERO3, far, ZERO3), 0.05
        )
    # 1e30 m is absurd but does not overflow: a finite command (the allocator saturates it)
    big = np.array([1e30, 0.0, 0.0])
    _, out = bs.control_step(
        model, state, bs.ControllerInputs(START_ETA, START_NU, ZERO3, big, ZERO3), 0.05
    )
    assert out.finite()


def test_a_reference_rate_that_overflows_is_refused_not_raised() -> None:
    """Found by the wrapper fuzz: z_r² of a 1e300 rad/s reference rate overflows a float."""
    model = _model(variant=1, observer=0)
    huge = np.array([1e30, 1e30, 1e300])
    inputs = bs.ControllerInputs(START_ETA, START_NU, ZERO3, ZERO3, huge)
    with pytest.raises(InputError, match=r"input out of range: reference\.r = 1e\+300"):
        bs.control_step(model, bs.controller_init(), inputs, 0.05)
