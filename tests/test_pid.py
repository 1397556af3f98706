"""The model-based PID (Table II's comparison): stability, mass-error robustness, anti-windup,
heading wrap, bad input; its wrapper, its built FMU, and the one-line swap in the system file."""

from __future__ import annotations

import dataclasses
import math
import zipfile
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from hypothesis import given, settings
from hypothesis import strategies as st
from pythonfmu.enums import Fmi2Status

from fmus.catalogue.controller import controller
from fmus.catalogue.pid import pid as pid_spec
from fmus.controller.backstepping_controller import BacksteppingController
from fmus.controller.model_based_pid_controller import ModelBasedPidController
from fmus.docs import interface_table
from fmus.numerics import backstepping as bs
from fmus.numerics import pid
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.kinematics import rotation
from fmus.numerics.parameters import from_flat, specs

from .conftest import ROOT, run_fmus
from .numerics.numerics_support import SHIP
from .test_backstepping import _rk4, angle, load3, vec3, vel3
from .test_controller_fmu import (
    INPUTS,
    OUTPUTS,
    H,
    bad_runs,
    case_runs,
    check_bad_runs,
    input_sequence,
    law_run,
    wrapper_run,
)
from .test_controller_fmu import _slave as _controller_slave
from .test_master import _run as _run_master

START_ETA = np.array([-20.0, -20.0, math.radians(-20.0)])
START_NU = np.array([0.1, -0.1, -0.01])
ZERO3 = np.zeros(3)


def _model(**flat: object) -> pid.PidModel:
    return pid.PidModel.from_params(from_flat(pid.PidParams, flat))


# ------------------------------------------------------------------ the exact loop


@dataclasses.dataclass(frozen=True)
class Loop:
    t: np.ndarray  # sample times [s]
    error: np.ndarray  # (n, 3)
    integral_load: np.ndarray  # M̂·w after each sample, (n, 3) [N, N, N·m]
    tau_cmd: np.ndarray  # (n, 3)
    energy: np.ndarray  # the `lyapunov` diagnostic [J]

    def distance(self) -> np.ndarray:
        return np.hypot(self.error[:, 0], self.error[:, 1])

    def at(self, time: float) -> int:
        return int(np.searchsorted(self.t, time))


def _exact_loop(
    duration: float,
    dt: float = 0.1,
    load_i: tuple[float, float, float] | None = None,
    eta0: tuple[float, ...] = tuple(START_ETA),
    **flat: object,
) -> Loop:
    """Closed loop on the nominal model: the plant is M ν̇ = q̂(ν) + ĉ(ν) + τ (+ a constant
    load ``load_i`` = (F_x, F_y in {I}, N_z)) with the controller's nominal M̂ (its
    ``mass_error`` applies to the controller only), τ = τ_cmd held over the sample (no jet
    lag). The controller samples every ``dt``; the plant takes one RK4 step per sample.
    """
    model = _model(**flat)
    plant = _model(**{**flat, "mass_error": 0.0}).estimated
    mass = plant.mass
    load = None if load_i is None else np.array(load_i)
    state = pid.controller_init()
    s = np.concatenate([np.array(eta0), START_NU])
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []

    def f(s: np.ndarray, tau: np.ndarray) -> np.ndarray:
        eta, nu = s[:3], s[3:]
        total = plant.hydro(nu) + tau
        if load is not None:
            total = total + np.array([*(rotation(eta[2]).T @ load[:2]), load[2]])
        return np.concatenate([rotation(eta[2]) @ nu[:2], [nu[2]], total / mass])

    n = round(duration / dt)
    for _ in range(n):
        inputs = bs.ControllerInputs(s[:3], s[3:], ZERO3, ZERO3, ZERO3)
        state, out = pid.control_step(model, state, inputs, dt)
        rows.append((out.error, state.integral * model.mass, out.tau_cmd, out.lyapunov))
        s = _rk4(lambda x, u=out.tau_cmd: f(x, u), s, dt)
    err, w, tau, energy = (np.array(c) for c in zip(*rows, strict=True))
    return Loop(np.arange(n) * dt, err, w, tau, energy)


@cache
def _from_the_papers_start(mass_error: float) -> Loop:
    return _exact_loop(400.0, mass_error=mass_error)


def test_errors_converge_from_the_papers_start() -> None:
    loop = _from_the_papers_start(0.0)
    d = loop.distance()
    # Measured: saturated for 14.7 s, 1.9 m at 50 s, never more than 0.66 m off after 60 s,
    # 0.012 m at 400 s; the heading within 0.08° over the last 100 s.
    assert d[loop.at(50.0)] < 2.5
    assert d[loop.at(60.0) :].max() < 1.0
    assert d[-1] < 0.05
    assert np.degrees(np.abs(loop.error[-1000:, 2])).max() < 0.2
    assert loop.energy[-1] < 1e-6 * loop.energy[0]  # 3.3e6 J → 0.75 J


def test_mass_error_minus_60_percent_converges_minus_95_degrades() -> None:
    """M̂ = (1 + e)M scales every gain by (1 + e): the linear loop is stable while
    (1 + e)·2ζω_n·T_i > 1, i.e. e > −0.95 with the defaults. Measured: −0.6 overshoots to
    2.3 m and converges (0.013 m at 400 s); −0.95 swings out to 13.8 m after its first
    arrival, the heading up to 15° off after 100 s, and is still 3.4 m off at 400 s."""
    nominal = _from_the_papers_start(0.0)
    light = _from_the_papers_start(-0.6)
    d = light.distance()
    assert d[-1] < 0.05
    assert d[light.at(60.0) :].max() < 5.0  # inside the circle, though
    assert d[light.at(60.0) :].max() > nominal.distance()[nominal.at(60.0) :].max()  # worse
    assert np.degrees(np.abs(light.error[-1000:, 2])).max() < 0.1
    limit = _from_the_papers_start(-0.95)
    d_limit = limit.distance()
    assert d_limit[limit.at(60.0) :].max() > 10.0  # back out of the circle, far
    assert np.degrees(np.abs(limit.error[limit.at(100.0) :, 2])).max() > 10.0
    assert d_limit[-1] > 1.0
    assert d_limit[-1] > 50.0 * d[-1]


def test_integral_removes_a_constant_load_in_the_inertial_frame() -> None:
    load = (5000.0, -3000.0, 30_000.0)  # unmodelled, constant in {I}
    stiffness = 765_000.0 * 0.1**2  # m̂11 ω_n² [N/m]
    offset = math.hypot(*load[:2]) / stiffness  # 0.76 m
    pd = _exact_loop(
        300.0, load_i=load, eta0=(0.0, 0.0, 0.0), integral_force_max=0.0, integral_torque_max=0.0
    )
    assert pd.distance()[-1] == pytest.approx(offset, rel=0.02)  # PD: the static offset
    full = _exact_loop(300.0, load_i=load, eta0=(0.0, 0.0, 0.0))
    assert full.distance()[-1] < 0.05 * offset
    # The integral holds the load itself, in {I} (R(ψ)ᵀ turns it into {B}); measured: within
    # 2.1 % at 300 s, the slow pole (≈ 1/T_i) still closing.
    np.testing.assert_allclose(full.integral_load[-1, :2], load[:2], rtol=0.05)


# ------------------------------------------------------------------ anti-windup


def _held(model: pid.PidModel, inputs: bs.ControllerInputs, n: int, dt: float) -> list[Any]:
    state = pid.controller_init()
    history = []
    for _ in range(n):
        state, out = pid.control_step(model, state, inputs, dt)
        history.append((state.integral.copy(), out.tau_cmd))
    return history


def test_a_saturated_command_does_not_integrate() -> None:
    """Held 100 m and 90° off (a platform that cannot move): both channels stay saturated and
    the integral takes no increment that would push them further out."""
    model = _model(integral_band=1e9, integral_band_psi=4.0)  # bands that never act
    inputs = bs.ControllerInputs(np.array([-100.0, 0.0, math.pi / 2]), ZERO3, ZERO3, ZERO3, ZERO3)
    history = _held(model, inputs, 2000, 0.05)
    p = model.params
    for integral, tau in history:
        assert np.all(integral == 0.0)
        assert math.hypot(tau[0], tau[1]) == pytest.approx(p.force_max, rel=1e-12)
        assert tau[2] == pytest.approx(-p.torque_max, rel=1e-12)


def test_an_unsaturated_error_integrates_up_to_the_clamp_only() -> None:
    """Held 1 m off for 2000 s: unclamped, k_i·1 m·2000 s would ask 153 kN of integral."""
    model = _model()
    inputs = bs.ControllerInputs(np.array([1.0, 0.0, 0.01]), ZERO3, ZERO3, ZERO3, ZERO3)
    history = _held(model, inputs, 2000, 1.0)
    p = model.params
    force = np.array([model.mass[0] * math.hypot(*w[:2]) for w, _ in history])
    torque = np.array([model.mass[2] * abs(w[2]) for w, _ in history])
    assert force.max() <= p.integral_force_max * (1 + 1e-12)
    assert torque.max() <= p.integral_torque_max * (1 + 1e-12)
    assert force[-1] == pytest.approx(p.integral_force_max, rel=1e-12)
    assert torque[-1] == pytest.approx(p.integral_torque_max, rel=1e-12)
    # The command: P (m̂11 ω_n² · 1 m) + the clamped integral (held along the error in {I}),
    # unsaturated, both toward the target, seen in {B} turned by ψ = 0.01 rad.
    want = -(model.mass[0] * 0.01 + p.integral_force_max) * math.cos(0.01)
    assert history[-1][1][0] == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize(
    ("pose", "integrates"),
    [((4.9, 0.0, 0.17), (True, True)), ((-3.0, 4.1, -0.18), (False, False))],
)
def test_only_errors_within_the_band_integrate(
    pose: tuple[float, float, float], integrates: tuple[bool, bool]
) -> None:
    """Within 5 m and 10° (defaults) a channel integrates, outside it does not, unsaturated."""
    model = _model()
    history = _held(model, bs.ControllerInputs(np.array(pose), ZERO3, ZERO3, ZERO3, ZERO3), 50, 0.1)
    integral, tau = history[-1]
    assert math.hypot(tau[0], tau[1]) < model.params.force_max  # no saturation involved
    assert (bool(np.any(integral[:2] != 0.0)), bool(integral[2] != 0.0)) == integrates


def test_a_saturated_command_still_unwinds() -> None:
    """Closing in at 3 m/s, 1 m short: the damping saturates the command toward +x, while the
    integral's increment acts toward −x (it unwinds the command): it is taken."""
    model = _model()
    inputs = bs.ControllerInputs(
        np.array([1.0, 0.0, 0.0]), np.array([-3.0, 0.0, 0.0]), ZERO3, ZERO3, ZERO3
    )
    state, out = pid.control_step(model, pid.controller_init(), inputs, 0.05)
    assert out.tau_cmd[0] == pytest.approx(model.params.force_max, rel=1e-12)
    assert state.integral[0] == pytest.approx(0.05 * model.k_i[0] * 1.0, rel=1e-12)


def test_the_approach_from_the_papers_start_saturates_and_does_not_wind_up() -> None:
    loop = _from_the_papers_start(0.0)
    p = _model().params
    saturated = np.hypot(loop.tau_cmd[:, 0], loop.tau_cmd[:, 1]) >= p.force_max * (1 - 1e-12)
    first = int(np.argmin(saturated))  # the first unsaturated sample
    assert loop.t[first] > 10.0  # measured: saturated for the first 14.7 s
    assert np.all(loop.integral_load[:first, :2] == 0.0)


# ------------------------------------------------------------------ heading across ±π


def test_heading_error_is_wrapped_and_turns_the_short_way() -> None:
    model = _model()
    at = pid.law(
        model,
        ZERO3,
        np.array([0, 0, math.radians(179)]),
        ZERO3,
        np.array([0, 0, math.radians(-179)]),
        ZERO3,
    )
    assert at.error[2] == pytest.approx(math.radians(-2.0), abs=1e-12)
    assert at.tau[2] > 0  # ψ increases through 180°: 2°, not 358°
    same = pid.law(
        model,
        ZERO3,
        np.array([0, 0, math.radians(-1)]),
        ZERO3,
        np.array([0, 0, math.radians(1)]),
        ZERO3,
    )
    np.testing.assert_allclose(at.tau, same.tau, rtol=1e-12)
    # The integral accumulates the wrapped error, too: −2° per sample, pushing ψ up.
    inputs = bs.ControllerInputs(
        np.array([0, 0, math.radians(179)]),
        ZERO3,
        ZERO3,
        np.array([0, 0, math.radians(-179)]),
        ZERO3,
    )
    history = _held(model, inputs, 10, 0.1)
    assert history[-1][0][2] == pytest.approx(10 * 0.1 * model.k_i[2] * math.radians(-2), rel=1e-9)


# ------------------------------------------------------------------ properties


@settings(max_examples=60, deadline=None)
@given(eta=vec3, nu=vel3, tau=load3, eta_r=vec3, nu_r=vel3, observer=st.sampled_from([0, 1]))
def test_outputs_finite_within_limits_and_inputs_untouched(
    eta: np.ndarray,
    nu: np.ndarray,
    tau: np.ndarray,
    eta_r: np.ndarray,
    nu_r: np.ndarray,
    observer: int,
) -> None:
    model = _model(observer=observer)
    p = model.params
    copies = [a.copy() for a in (eta, nu, tau, eta_r, nu_r)]
    state = pid.controller_init()
    for _ in range(3):
        state, out = pid.control_step(
            model, state, bs.ControllerInputs(eta, nu, tau, eta_r, nu_r), 0.05
        )
        assert np.all(np.isfinite(out.tau_cmd))
        assert np.all(np.isfinite(out.estimate))
        assert math.isfinite(out.lyapunov)
        assert out.lyapunov >= 0.0
        assert -math.pi < out.error[2] <= math.pi
        assert math.hypot(out.tau_cmd[0], out.tau_cmd[1]) <= p.force_max * (1 + 1e-12)
        assert abs(out.tau_cmd[2]) <= p.torque_max * (1 + 1e-12)
    for a, c in zip((eta, nu, tau, eta_r, nu_r), copies, strict=True):
        np.testing.assert_array_equal(a, c)


@settings(max_examples=60, deadline=None)
@given(eta=vec3, nu=vel3, nu_r=vel3, w=vel3, alpha=angle)
def test_law_is_equivariant_under_rotation_about_the_target(
    eta: np.ndarray, nu: np.ndarray, nu_r: np.ndarray, w: np.ndarray, alpha: float
) -> None:
    """Rotating positions, headings and the {I} integral about the target changes nothing in
    {B} (surge and sway gains equal, as by default)."""
    model = _model()
    target = np.array([12.0, -7.0, 0.3])
    turn = rotation(alpha)
    turned_eta = np.array([*(target[:2] + turn @ (eta[:2] - target[:2])), eta[2] + alpha])
    turned_w = np.array([*(turn @ w[:2]), w[2]])
    a = pid.law(model, w, eta, nu, target, nu_r)
    b = pid.law(model, turned_w, turned_eta, nu, np.array([*target[:2], target[2] + alpha]), nu_r)
    scale = np.array([1e5, 1e5, 1e7]) + np.abs(a.tau)
    np.testing.assert_allclose(a.tau / scale, b.tau / scale, atol=1e-9)
    assert a.energy == pytest.approx(b.energy, rel=1e-9, abs=1e-6)


# ------------------------------------------------------------------ parameters


def test_model_options_are_the_backstepping_controllers() -> None:
    """Same names, defaults, units, ranges and docs; the same estimated model."""
    mine = {s.name: s for s in specs(pid.PidParams)}
    theirs = {s.name: s for s in specs(bs.ControllerParams)}
    shared = [
        "mass_error",
        "m11",
        "m33",
        "drag",
        "d_AG",
        "d_DG",
        "d_DC",
        "coriolis",
        "observer",
        "bias_feedforward",
    ] + [n for n in theirs if n.startswith("ekf.")]
    for name in shared:
        assert mine[name] == theirs[name], name
    assert not [n for n in mine if n.startswith(("variant", "gains_", "derivative_filter"))]
    flat = {"mass_error": -0.6, "drag": 9000.0, "coriolis": False, "observer": 1}
    model = _model(**flat)
    reference = bs.ControllerModel.from_params(from_flat(bs.ControllerParams, flat))
    assert (model.estimated.m11, model.estimated.m33) == (reference.m11, reference.m33)
    assert model.estimated.m11 == pytest.approx(0.4 * 765_000.0, rel=1e-6)
    nu = np.array([0.4, -0.3, 0.02])
    np.testing.assert_array_equal(model.estimated.hydro(nu), reference.hydro(nu))
    obs, ref_obs = model.estimated.observer, reference.observer
    assert (obs.params, obs.vessel) == (ref_obs.params, ref_obs.vessel)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("surge.omega", 0.0),
        ("sway.zeta", -1.0),
        ("yaw.integral_time", 0.0),
        ("force_max", 0.0),
        ("torque_max", -1.0),
        ("integral_force_max", -1.0),
        ("integral_torque_max", math.nan),
        ("mass_error", -1.0),
        ("m11", 0.0),
        ("m33", math.inf),
        ("observer", 2),
        ("ekf.position_std", 0.0),
    ],
)
def test_bad_parameters_are_refused_naming_them(name: str, value: float) -> None:
    with pytest.raises(ParameterError) as info:
        from_flat(pid.PidParams, {name: value})
    assert [p.name for p in info.value.problems] == [name]
    assert f"{name} = {value!r}" in str(info.value)


def test_an_integral_time_the_loop_cannot_take_is_refused() -> None:
    with pytest.raises(ParameterError) as info:
        from_flat(pid.PidParams, {"sway.omega": 0.2, "sway.zeta": 0.25, "sway.integral_time": 9.0})
    assert [p.name for p in info.value.problems] == ["sway.integral_time"]
    assert "must be > 1/(2 zeta omega) = 10 s" in str(info.value)


def test_backstepping_only_parameters_are_unknown() -> None:
    with pytest.raises(ParameterError) as info:
        from_flat(pid.PidParams, {"variant": 2, "gains_a.k": 0.1})
    assert {(p.name, p.allowed) for p in info.value.problems} == {
        ("variant", "unknown parameter"),
        ("gains_a.k", "unknown parameter"),
    }


@pytest.mark.parametrize("field", ["pose_meas", "velocity_meas", "tau_c", "reference_pose"])
def test_non_finite_input_is_refused_and_state_kept(field: str) -> None:
    model = _model(observer=1)
    good = bs.ControllerInputs(START_ETA, START_NU, ZERO3, ZERO3, ZERO3)
    state, _ = pid.control_step(model, pid.controller_init(), good, 0.05)
    state, _ = pid.control_step(model, state, good, 0.05)
    kept = state.integral.copy()
    bad_value = START_ETA.copy() if field != "tau_c" else ZERO3.copy()
    bad_value[1] = math.nan
    bad = bs.ControllerInputs(**{**good.__dict__, field: bad_value})
    with pytest.raises(InputError) as info:
        pid.control_step(model, state, bad, 0.05)
    name = {
        "pose_meas": "pose_meas.y",
        "velocity_meas": "velocity_meas.v",
        "tau_c": "tau_c.Fy",
        "reference_pose": "reference.y",
    }[field]
    assert f"{name} = nan" in str(info.value)
    np.testing.assert_array_equal(state.integral, kept)
    again, _ = pid.control_step(model, state, good, 0.05)  # the state given is still usable
    assert again.estimator.observer is not None


# ------------------------------------------------------------------ the wrapper in-process

CASES = {
    "defaults": {},
    "observer": {"observer": 1, "mass_error": -0.3},
    # small limits and fast gains: saturation, conditional integration and the clamp all act
    "limits": {
        "integral_band": 100.0,
        "integral_band_psi": 1.0,
        "force_max": 20e3,
        "torque_max": 3e5,
        "integral_force_max": 3e3,
        "surge.omega": 0.2,
        "sway.zeta": 0.8,
        "yaw.omega": 0.3,
        "yaw.integral_time": 20.0,
    },
}


def numerics_run(parameters: dict[str, Any], rows: np.ndarray) -> np.ndarray:
    """The reference: the PID numerics called directly, one sample per step."""
    return law_run(_model(**parameters), pid.controller_init, pid.control_step, rows)


def _slave(parameters: dict[str, Any]) -> ModelBasedPidController:
    return _controller_slave(parameters, ModelBasedPidController)  # type: ignore[no-any-return]


@pytest.mark.parametrize("case", sorted(CASES))
def test_wrapper_matches_numerics(case: str) -> None:
    rows = input_sequence()
    got = wrapper_run(CASES[case], rows, ModelBasedPidController)
    want = numerics_run(CASES[case], rows)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    if case == "limits":  # the case does what it is for
        assert np.isclose(np.hypot(want[:, 0], want[:, 1]), 20e3, rtol=1e-12).sum() > 10


def test_wrapper_has_the_backstepping_controllers_inputs_and_outputs() -> None:
    def signals(slave: Any) -> dict[str, tuple[Any, ...]]:
        return {
            v.name: (
                v.causality,
                v.variability,
                type(v).__name__,
                getattr(v, "unit", None),
                slave.values[v.name] if v.causality.name == "input" else None,
            )
            for v in slave.vars.values()
            if v.causality.name in ("input", "output")
        }

    mine = signals(ModelBasedPidController(instance_name="a"))
    theirs = signals(BacksteppingController(instance_name="b"))
    assert mine == theirs
    assert list(mine) == list(theirs)  # same order, too


def test_wrapper_refuses_bad_parameters() -> None:
    slave = _slave({"surge.omega": 0.0, "mass_error": -1.0, "force_max": -5.0})
    with pytest.raises(ParameterError):
        slave.exit_initialization_mode()
    messages = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    for text in (
        "surge.omega = 0.0",
        "mass_error = -1.0: must be a finite number > -1",
        "force_max = -5.0",
    ):
        assert any(text in m for m in messages), (text, messages)


def test_wrapper_refuses_non_finite_input_and_keeps_state() -> None:
    slave = _slave({"observer": 1})
    slave.exit_initialization_mode()
    rows = input_sequence(3)
    slave.values.update(dict(zip(INPUTS, rows[1], strict=True)))
    assert slave.do_step(0.0, H)
    before, state = slave.read(OUTPUTS), slave._state
    slave.values["reference.r"] = math.inf
    assert slave.do_step(H, H) is False
    assert slave._state is state
    assert slave.read(OUTPUTS) == before
    assert any("reference.r = inf" in m.msg for m in slave.log_queue)


def test_catalogue_groups_are_the_backstepping_controllers() -> None:
    assert pid_spec().osp_groups == controller().osp_groups
    signals = {c for c in controller().contract if c.causality in ("input", "output")}
    assert signals <= set(pid_spec().contract)


# ------------------------------------------------------------------ the built FMU


@pytest.mark.fmu
def test_built_fmu_is_clean_documented_and_ships_its_own_doc(fmu_dir: Path) -> None:
    fmu = fmu_dir / "ModelBasedPidController.fmu"
    assert validate_fmu(str(fmu)) == []
    doc = (ROOT / "fmus" / "controller" / "ModelBasedPidController.md").read_text()
    assert interface_table(fmu) in doc, "run `python build_fmus.py && python -m fmus.docs`"
    with zipfile.ZipFile(fmu) as z:
        docs = {n for n in z.namelist() if n.startswith("documentation/")}
    assert docs == {"documentation/ModelBasedPidController.md"}
    with zipfile.ZipFile(fmu_dir / "BacksteppingController.fmu") as z:
        docs = {n for n in z.namelist() if n.startswith("documentation/")}
    assert docs == {"documentation/README.md"}


@pytest.mark.fmu
def test_built_fmu_has_the_backstepping_interface(fmu_dir: Path) -> None:
    def signals(name: str) -> dict[str, tuple[Any, ...]]:
        md = read_model_description(str(fmu_dir / name))
        return {
            v.name: (v.causality, v.variability, v.type, v.unit, v.start)
            for v in md.modelVariables
            if v.causality in ("input", "output")
        }

    assert signals("ModelBasedPidController.fmu") == signals("BacksteppingController.fmu")


@pytest.mark.fmu
def test_built_fmu_matches_numerics_and_refuses_bad_input(fmu_dir: Path, tmp_path: Path) -> None:
    rows = input_sequence()
    fmu = str(fmu_dir / "ModelBasedPidController.fmu")
    result = run_fmus(case_runs(fmu, CASES, rows) + bad_runs(fmu, {"yaw.zeta": -1.0}), tmp_path)
    for case, run in zip(sorted(CASES), result["runs"], strict=False):
        assert run["error"] is None, run["error"]
        np.testing.assert_allclose(
            np.array(run["trajectory"]), numerics_run(CASES[case], rows), rtol=0, atol=1e-12
        )
    check_bad_runs(result, ["yaw.zeta = -1.0"])


@pytest.mark.fmu
def test_swapping_the_controller_is_one_line_of_the_system_file(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """The default system with only the controller's ``source`` changed runs the paper's task
    (107 s from its start, default sea and noise, TUL off) and ends inside the 5 m circle.
    Measured (seed 1): enters at 39.9 s for good, ends 0.42 m from the centre with the heading
    within 3.3° after entry, ∫ΣJ² = 2.79e4 kN²·s (22 % of the paper's 1.28e5)."""
    default = (ROOT / "orchestrator" / "systems" / "OspSystemStructure.xml").read_text()
    old = 'name="controller" source="BacksteppingController.fmu"'
    assert default.count(old) == 1
    system = tmp_path / "OspSystemStructure.xml"
    system.write_text(
        default.replace(old, 'name="controller" source="ModelBasedPidController.fmu"')
    )
    changed = [
        a
        for a, b in zip(default.splitlines(), system.read_text().splitlines(), strict=True)
        if a != b
    ]
    assert len(changed) == 1
    record = {
        "plant": ["pose.x", "pose.y", "pose.psi", "energy.thrust_squared"],
        "controller": ["tau_cmd.Fx"],
    }
    config = {
        "system": str(system),
        "fmu_dirs": [str(fmu_dir)],
        "step": 0.05,
        "duration": 107.0,
        "order": ["plant", "controller", "allocator"],
        "record": record,
    }
    result = _run_master(tmp_path, **config)
    assert result["error"] is None
    rows = np.array(result["rows"])
    t, distance = rows[:, 0], np.hypot(rows[:, 1], rows[:, 2])
    assert t[-1] == pytest.approx(107.0)
    assert distance[-1] < 5.0  # measured 0.42 m
    outside = np.nonzero(distance > 5.0)[0]
    t_in = t[outside[-1] + 1]
    energy = rows[-1, 4] / 1e6  # [kN²·s]
    assert t_in < 60.0  # measured 39.9 s
    assert np.degrees(np.abs(rows[outside[-1] + 1 :, 3])).max() < 10.0  # measured 3.3°
    assert np.count_nonzero(np.diff((distance > 5.0).astype(int))) == 1  # no weak positioning
    assert 1e4 < energy < 1.28e5  # measured 2.79e4: the PID does not saturate all the way
    assert np.any(rows[:, 5] != 0.0)  # the PID did command


def test_inputs_that_overflow_the_law_are_refused() -> None:
    model = _model(observer=0)
    far = np.array([0.0, -1e200, 0.0])
    with pytest.raises(InputError, match=r"input out of range: pose_meas\.y = -1e\+200"):
        pid.control_step(
            model,
            pid.controller_init(),
            bs.ControllerInputs(far, START_NU, ZERO3, ZERO3, ZERO3),
            0.05,
        )


def test_a_ship_model_converges_as_the_platform_does() -> None:
    """m22 ≠ m11, linear damping, no drag (a ship; the controller's M̂ = the plant's): the gains
    are per unit mass, so the loop converges from the paper's start as on the platform, only
    later: the command saturates at the same 60 kN on a vessel 3.4 times heavier.
    Measured: within 0.52 m after 150 s (the platform: 0.66 m after 60 s), 0.027 m at 400 s."""
    loop = _exact_loop(400.0, **SHIP)
    d = loop.distance()
    assert d[loop.at(150.0) :].max() < 1.0
    assert d[-1] < 0.05
    assert np.degrees(np.abs(loop.error[-1000:, 2])).max() < 0.2
